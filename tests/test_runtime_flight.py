"""Generated scripts flown against a small in-test ArduCopter stand-in (speeded up 20x), as separate processes.

The stand-in (FakeCopter) speaks real MAVLink over TCP: HEARTBEAT, SYSTEM_TIME, GPS_RAW_INT, EKF_STATUS_REPORT,
GLOBAL_POSITION_INT; it obeys DO_SET_MODE, ARM, NAV_TAKEOFF, guided MISSION_ITEM_INT / SET_POSITION_TARGET, LAND,
RTL, CONDITION_YAW and records every command. It is not flyaq.sitl (that simulator was not available to this suite).
"""

from __future__ import annotations

import signal
import time


def test_full_flight_with_track_loop(rig_factory):
    rig = rig_factory()
    rig.wait_log("state 4 ")  # hovering for done_T0_d2
    assert rig.d2_out.send(["d1"], "done", "done_T0_d2", timeout=20) == []
    rig.wait_log("state 8 ")  # NotifyTrack
    assert rig.gs.send_track("m", timeout=20) == []  # visit again
    deadline = time.monotonic() + 60
    while rig.copter.photos() < 4 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert rig.gs.send_track("m_prime", timeout=20) == []
    assert rig.wait_exit() == 0, rig.log()[-3000:]
    c = rig.copter
    # one camera command per photo: the autopilot's DO_DIGICAM_CONTROL (no camera trigger in the rig's swarm),
    # never a second IMAGE_START_CAPTURE beside it (two images of one point)
    assert c.photos() == 4 and sum(1 for x in c.commands if x[0] == 2000) == 0
    assert not c.armed and c.alt == 0.0
    assert abs(c.lat - 44.0) < 1e-5 and abs(c.lon - 11.0) < 1e-5
    assert [m["name"] for m in rig.gs.received("done")] == ["done_PGT_d1"]
    assert [m["name"] for m in rig.gs.received("report")] == ["hotspot", "hotspot"]
    assert [m["name"] for m in rig.d2.messages() if m["kind"] == "done"] == ["done_PGT_d1"]
    assert "FAILSAFE" not in rig.log()


def test_found_target_skips_the_rest_of_the_task(rig_factory):
    rig = rig_factory(found_after_photos=1)
    rig.wait_log("state 4 ")
    rig.d2_out.send(["d1"], "done", "done_T0_d2", timeout=20)
    rig.wait_log("state 8 ")
    rig.gs.send_track("m_prime", timeout=20)
    assert rig.wait_exit() == 0, rig.log()[-3000:]
    assert rig.copter.photos() == 1
    assert "detector: found 'tg'" in rig.log()
    assert not [x for x in rig.copter.commands if x[0] == 115 and x[1] == 90.0 and x[2] == 0 and x[3] == 0][1:]
    assert rig.gs.received("report") == []  # the report action was skipped too


def test_hover_timeout_reports_and_rtl_on_vehicle_clock(rig_factory):
    t0 = time.monotonic()
    rig = rig_factory(timeouts={"hover_timeout_s": 120.0})  # 120 s of vehicle time = 6 s at 20x
    assert rig.wait_exit(60) == 3
    assert time.monotonic() - t0 < 45
    assert "FAILSAFE hover" in rig.log() and "FAILSAFE retrace home" in rig.log()
    assert rig.copter.mode == 9 and 6 not in rig.copter.modes  # back by its route and landed, never RTL
    (rep,) = rig.gs.wait_for(lambda m: m["kind"] == "report", 10)
    assert rep["data"]["failsafe"] == "hover" and rep["data"]["state"]["index"] == 4


def test_heartbeat_loss_holds_then_rtl(rig_factory):
    rig = rig_factory(heartbeat_stop_at=40.0)  # vehicle seconds: after the take-off, before the hover ends
    assert rig.wait_exit(60) == 3
    log = rig.log()
    assert "FAILSAFE heartbeat" in log and "FAILSAFE hold" in log and "SmartRTL" in log
    modes = rig.copter.modes
    # LOITER, then (the vehicle still silent, so the retrace cannot be flown) the vehicle's own SmartRTL
    assert 5 in modes and modes[-1] == 21 and 6 not in modes
    assert rig.gs.wait_for(lambda m: m["kind"] == "report" and m["data"]["failsafe"] == "heartbeat", 10)


def test_sigterm_returns_to_launch(rig_factory):
    rig = rig_factory()
    rig.wait_log("state 4 ")
    rig.proc.send_signal(signal.SIGTERM)
    assert rig.wait_exit(30) == 3
    assert "FAILSAFE interrupt" in rig.log() and "FAILSAFE retrace home" in rig.log()
    assert rig.copter.modes[-1] == 9
