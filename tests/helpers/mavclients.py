"""Third-party MAVLink ground stations driven against flyaq's simulated vehicles: MAVProxy run headless with a
``wp load`` once the link is up, and a mission read back from a vehicle with pymavlink, as a ground station does."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys

import pytest

__all__ = ["TIMEOUT", "mavproxy_command", "start_wp_load", "stop_session", "download_mission"]

TIMEOUT = 30.0


def mavproxy_command() -> list:
    """The command line that runs MAVProxy with this Python; the test is skipped where it is not installed."""
    exe = shutil.which("mavproxy.py")
    if exe is None:
        pytest.skip("mavproxy.py not installed")
    return [sys.executable, exe]


def start_wp_load(cmd, endpoint, wpl, cwd):
    """MAVProxy headless on ``endpoint``, started in a session of its own: ``wp load WPL`` once the link is up
    (flyaq.sitl.mavproxy_afterlink); stop it with :func:`stop_session`."""
    env = dict(os.environ, HOME=str(cwd))  # no ~/.mavinit.scr of the developer
    return subprocess.Popen(
        cmd + [f"--master={endpoint}", "--daemon", "--non-interactive", "--no-state",
               "--load-module=flyaq.sitl.mavproxy_afterlink", f"--cmd=afterlink wp load {wpl}"],
        cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        start_new_session=True)


def stop_session(proc) -> str:
    """Stop a process started in a session of its own (SIGTERM, SIGKILL after 10 s); what it printed."""
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        return proc.communicate(timeout=10)[0].decode(errors="replace")
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.communicate()[0].decode(errors="replace")


def download_mission(endpoint) -> list:
    """Every mission item of the vehicle at ``endpoint`` (seq 0, its home, included) as MISSION_ITEM_INT."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(endpoint, source_system=254)
    try:
        assert m.wait_heartbeat(timeout=TIMEOUT) is not None, "no heartbeat"
        m.mav.mission_request_list_send(1, 1, 0)
        count = m.recv_match(type="MISSION_COUNT", blocking=True, timeout=TIMEOUT).count
        got = []
        for seq in range(count):
            m.mav.mission_request_int_send(1, 1, seq, 0)
            w = m.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=TIMEOUT,
                             condition=f"MISSION_ITEM_INT.seq=={seq}")
            assert w is not None, f"item {seq} not downloaded"
            got.append(w)
        return got
    finally:
        m.close()
