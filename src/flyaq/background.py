"""Saving large models, and computing pure results, in a forked process while this one goes on (POSIX, two cores
or more).

``flyaq transform`` of 100 drones writes a 21 MB QBL file: 1.3 s of one core, spent serialising ~200,000 elements,
while the other core idles. A forked child has the whole model already (copy-on-write: it copies only the pages it
touches, ~300 MB for that model) and writes the file while the parent writes the other models, generates the
scripts and computes the plan table. The parent then waits for it; a failure of the child (its one-line error sent
through a pipe, or its death) becomes the parent's error, so nothing is renamed into place.

Used only where it cannot go wrong: a fork start method (Linux, BSD, macOS' os.fork), at least two usable cores, no
other thread in the process (a thread holding a lock at the fork would leave the child stuck), and a model big
enough to be worth a process (smaller ones are saved in place: the same bytes either way).

>>> job = save_in_background(ms, [(qbl, tmp / "mission.qbl.xmi")])   # doctest: +SKIP
>>> other_work()                                                 # doctest: +SKIP
>>> job.wait()                                                   # doctest: +SKIP

(``wait`` raises FlyaqError if the child failed.)

:func:`call_in_background` is the same for a computation whose value comes back pickled (planning uses it to plan
half of the tasks that do not depend on each other); a child that fails gives no value, and the parent computes it.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import threading

from .errors import FlyaqError

__all__ = ["BackgroundSave", "save_in_background", "BackgroundCall", "call_in_background", "can_fork",
           "usable_cores"]


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def can_fork() -> bool:
    return hasattr(os, "fork") and usable_cores() >= 2 and threading.active_count() == 1


class _Child:
    """A forked child running ``body(write_end)`` (its exit status: 0 when the body returns, 1 if it raises),
    with a pipe back to this process; :meth:`_join` reads what it wrote and reaps it, :meth:`cancel` stops it."""

    def __init__(self, body):
        self.done = False
        read_end, write_end = os.pipe()
        # buffered output would be written twice (by the parent and by the child's exit)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the child: leave without running the parent's exit handlers
            code = 1
            try:
                os.close(read_end)
                signal.signal(signal.SIGINT, signal.SIG_DFL)
                body(write_end)
                code = 0
            except BaseException:  # noqa: BLE001 - the body reports its own errors through the pipe
                pass
            finally:
                os._exit(code)
        os.close(write_end)
        self.pid, self._read_end = pid, read_end

    def _join(self) -> tuple[bytes, int]:
        """Everything the child wrote, and its exit code (negative: the signal that killed it)."""
        with os.fdopen(self._read_end, "rb") as pipe:
            data = pipe.read()
        _, status = os.waitpid(self.pid, 0)
        self.done = True
        return data, os.waitstatus_to_exitcode(status)

    def cancel(self):
        """Stop the child (an error elsewhere, Ctrl-C) and reap it."""
        if self.done:
            return
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            os.close(self._read_end)
        except OSError:
            pass
        os.waitpid(self.pid, 0)
        self.done = True


class BackgroundSave(_Child):
    """A child process saving each ``(root, path)`` of ``jobs`` with ``ms.save``; :meth:`wait` joins it."""

    def __init__(self, ms, jobs):
        self.paths = [path for _, path in jobs]

        def save(write_end):
            current = jobs[0][1]
            try:
                for root, path in jobs:
                    current = path
                    ms.save(root, path)
            except BaseException as exc:  # everything goes back to the parent as one line
                try:
                    os.write(write_end, f"{os.path.basename(current)}\n{exc}".encode("utf-8", "replace")[:4000])
                except Exception:  # noqa: BLE001
                    pass
                raise
        super().__init__(save)

    def wait(self):
        """Wait for the child; FlyaqError naming the file if it did not save it."""
        if self.done:
            return
        data, code = self._join()
        message = data.decode("utf-8", "replace").strip()
        missing = [p for p in self.paths if not os.path.exists(p)]
        if code != 0 or missing:
            name, _, why = message.partition("\n") if message else ("", "", "")
            name = name or os.path.basename((missing or self.paths)[0])
            why = why or (f"the writing process was killed by signal {-code}" if code < 0
                          else f"the writing process exited with status {code}")
            raise FlyaqError(f"{name}: not written: {why}")


def save_in_background(ms, jobs) -> BackgroundSave:
    """Start a child saving ``jobs`` (``[(root, path), ...]``, in order)."""
    return BackgroundSave(ms, list(jobs))


class BackgroundCall(_Child):
    """A child process computing ``fn()``; :meth:`result` returns its value (pickled back through a pipe).

    For pure computations the parent could do itself: a child that fails in any way (an exception, a value that
    does not pickle, its death) yields ``default`` and the caller computes the value itself, so the outcome, errors
    included, is the one the parent alone would give.

    >>> job = call_in_background(lambda: sum(range(10)))   # doctest: +SKIP
    >>> job.result(None)                                    # doctest: +SKIP
    45
    """

    def __init__(self, fn):
        def compute(write_end):
            data = pickle.dumps(fn(), protocol=pickle.HIGHEST_PROTOCOL)
            with os.fdopen(write_end, "wb") as pipe:
                pipe.write(data)
        super().__init__(compute)

    def result(self, default=None):
        """The child's value, or ``default`` if it gave none."""
        if self.done:
            raise RuntimeError("result() was already taken")
        data, code = self._join()
        if code != 0:
            return default
        try:
            return pickle.loads(data)  # noqa: S301 - our own child's bytes through a private pipe
        except Exception:  # noqa: BLE001
            return default


def call_in_background(fn) -> BackgroundCall:
    """Start a child computing ``fn()`` (see :class:`BackgroundCall`)."""
    return BackgroundCall(fn)
