"""flyaq sitl stops on SIGINT or SIGTERM without a Python signal handler: the stop signals are blocked in every
thread and taken by the main thread with sigwait, so no handler can deadlock on a lock the main thread holds (a
handler setting the threading.Event the main thread waited on once left the process running after SIGTERM)."""

import os
import signal
import subprocess
import sys
import threading

import pytest

from flyaq.sitl.__main__ import STOP_SIGNALS, _block_stop_signals, _wait_for_stop

pytestmark = pytest.mark.skipif(not hasattr(signal, "sigwait"), reason="POSIX signals")


def test_the_stop_signal_is_taken_by_sigwait_and_no_handler_is_installed():
    before = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    main = threading.get_ident()
    blocked = _block_stop_signals()
    try:
        # sent to this thread only (other threads of the test process may have it unblocked): pending, then taken
        timer = threading.Timer(0.1, signal.pthread_kill, (main, signal.SIGTERM))
        timer.start()
        _wait_for_stop(blocked)
        timer.join()
        assert {s: signal.getsignal(s) for s in STOP_SIGNALS} == before
        assert not set(signal.sigpending()) & set(STOP_SIGNALS)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def test_two_interrupts_in_a_row_stop_it_cleanly():
    proc = subprocess.Popen([sys.executable, "-m", "flyaq.sitl", "--drones", "1", "--port-base", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"), start_new_session=True)
    try:
        assert proc.stdout.readline().startswith("vehicle 1: tcp:127.0.0.1:")
        proc.send_signal(signal.SIGINT)
        proc.send_signal(signal.SIGINT)  # a second Ctrl-C while it stops: taken too, no traceback
        out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0 and err == "", err
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
