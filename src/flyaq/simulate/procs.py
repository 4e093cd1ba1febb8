"""The processes of a run: one ``flyaq simulate`` per plan folder, and script processes that die with it.

* :func:`lock_plan` takes an exclusive, non-blocking ``flock`` on ``DIR/.flyaq-simulate.lock``: a second run of the
  same folder is refused at once with one line (two runs would interleave their rows in the same ``events.csv``
  and ``telemetry.csv``). The kernel drops the lock when the holder exits, however it exits, so a killed run never
  leaves a stale lock behind.
* :func:`die_with_parent` is the ``preexec_fn`` of every script: on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, so
  a SIGKILL of ``simulate`` (which no handler can see) still ends every script; the vehicle of a script that dies
  so falls back on its own GCS failsafe (SmartRTL home).

Example::

    fh = lock_plan(plan_dir)       # FlyaqError if another run holds it
    subprocess.Popen(argv, preexec_fn=die_with_parent())
"""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

from ..errors import FlyaqError

__all__ = ["lock_plan", "die_with_parent", "LOCK_NAME", "EXIT_FOR_SIGNAL"]

LOCK_NAME = ".flyaq-simulate.lock"
PR_SET_PDEATHSIG = 1
# what a shell reports for a command ended by these signals, and what an interrupted simulate exits with
EXIT_FOR_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


def lock_plan(plan_dir):
    """Hold ``DIR/.flyaq-simulate.lock`` exclusively; returns the open file (closing it releases the lock)."""
    import fcntl

    path = Path(plan_dir) / LOCK_NAME
    try:
        fh = open(path, "a+", encoding="ascii")
    except OSError as exc:
        raise FlyaqError(f"{plan_dir}: cannot create the run lock {LOCK_NAME}: {exc.strerror}") from None
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        holder = fh.read(32).strip()
        fh.close()
        raise FlyaqError(f"{plan_dir}: another flyaq simulate is flying this plan"
                         f"{f' (pid {holder})' if holder.isdigit() else ''}; wait for it to end") from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh


def die_with_parent():
    """A ``preexec_fn`` that makes the child receive SIGKILL when its parent dies (Linux), or None elsewhere."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)  # resolved before the fork: the child only calls it
    prctl = libc.prctl
    parent = os.getpid()

    def preexec():
        prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        if os.getppid() != parent:  # the parent died before prctl took effect
            os._exit(1)

    return preexec
