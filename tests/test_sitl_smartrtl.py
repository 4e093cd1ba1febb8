"""The simulated ArduCopter's SmartRTL (mode 21) and GCS failsafe: the return retraces the flown path."""

from __future__ import annotations

import math

from flyaq.sitl.autopilot import GUIDED, LAND, SMART_RTL
from flyaq.sitl.clock import SimClock
from flyaq.sitl.smartrtl import Breadcrumbs, simplify
from flyaq.sitl.vehicle import Vehicle


def _fly(v, clock, seconds, track=None):
    for _ in range(int(seconds / clock.step)):
        clock.advance()
        v.step(clock.step)
        if track is not None:
            track.append((v.body.n, v.body.e, v.body.alt, v.mode))


def _airborne_at(v, clock, waypoints):
    """Arm in GUIDED, take off to 10 m, fly the waypoints (n, e, alt), each until reached."""
    _fly(v, clock, 3.0)
    assert v.set_mode(GUIDED)[0] and v.arm()[0] and v.takeoff(10.0)[0]
    _fly(v, clock, 8.0)
    for n, e, a in waypoints:
        assert v.guided_goto(n, e, a)
        for _ in range(4000):
            _fly(v, clock, 0.5)
            if math.dist(v.here(), (n, e, a)) < 0.5:
                break
        else:
            raise AssertionError(f"waypoint {(n, e, a)} not reached")


def test_smart_rtl_retraces_the_flown_path_around_a_corner_and_lands_at_home():
    clock = SimClock(speedup=1.0, step=0.05)
    v = Vehicle(1, (44.0, 11.0, 0.0), clock)
    # an L: 60 m north, then 60 m east. The straight line home cuts the corner (the square's inside, where a
    # no-fly zone would be); the retrace must not
    _airborne_at(v, clock, [(60.0, 0.0, 10.0), (60.0, 60.0, 10.0)])
    track = []
    assert v.set_mode(SMART_RTL)[0]
    _fly(v, clock, 120.0, track)
    assert not v.armed and v.body.on_ground
    assert math.hypot(v.body.n, v.body.e) < 1.0  # landed at home
    flown = [(n, e) for n, e, _, _ in track]
    # every point of the return is within SRTL_ACCURACY (+ tracking) of the outbound L, never inside the corner
    worst = max(min(abs(e), 60.0 - n if n <= 60.0 else 0.0) if e < 58.0 else abs(n - 60.0) for n, e in flown)
    assert worst < 3.0, worst
    assert all(not (10.0 < n < 50.0 and 10.0 < e < 50.0) for n, e in flown)


def test_gcs_failsafe_flies_smart_rtl_after_the_ground_station_falls_silent():
    clock = SimClock(speedup=1.0, step=0.05)
    v = Vehicle(1, (44.0, 11.0, 0.0), clock, params={"FS_GCS_ENABLE": 4, "FS_GCS_TIMEOUT": 5})
    _airborne_at(v, clock, [(40.0, 0.0, 10.0)])
    _fly(v, clock, 10.0)
    assert v.mode == GUIDED  # no GCS ever heard: no failsafe (as ArduPilot)
    v.last_gcs_heartbeat = clock.now
    _fly(v, clock, 4.0)
    assert v.mode == GUIDED
    _fly(v, clock, 1.5)
    assert v.mode == SMART_RTL and v.gcs_failsafe
    _fly(v, clock, 60.0)
    assert not v.armed and math.hypot(v.body.n, v.body.e) < 1.0


def test_smart_rtl_is_refused_without_a_path_and_the_failsafe_lands():
    clock = SimClock(speedup=1.0, step=0.05)
    v = Vehicle(1, (44.0, 11.0, 0.0), clock, params={"FS_GCS_ENABLE": 4, "SRTL_POINTS": 3})
    _airborne_at(v, clock, [(30.0, 0.0, 10.0), (30.0, 30.0, 10.0), (0.0, 30.0, 12.0)])
    assert not v.breadcrumbs.active  # an unsimplifiable path of more than 3 points: deactivated
    assert not v.set_mode(SMART_RTL)[0]
    v.last_gcs_heartbeat = clock.now
    _fly(v, clock, 6.0)
    assert v.mode == LAND


def test_breadcrumbs_prune_a_closed_loop_and_simplify_straight_runs():
    b = Breadcrumbs((0.0, 0.0, 0.0))
    for k in range(1, 11):  # 20 m north
        b.record((2.0 * k, 0.0, 0.0), 2.0, 300)
    for k in range(1, 6):  # 10 m east, 10 m south, back west: a loop closing at (10, 0)
        b.record((20.0, 2.0 * k, 0.0), 2.0, 300)
    for k in range(1, 6):
        b.record((20.0 - 2.0 * k, 10.0, 0.0), 2.0, 300)
    for k in range(1, 6):
        b.record((10.0, 10.0 - 2.0 * k, 0.0), 2.0, 300)
    assert b.points[-1] == (10.0, 0.0, 0.0) and (20.0, 10.0, 0.0) not in b.points
    assert b.return_path()[-1] == (2.0, 0.0, 0.0)
    line = [(float(i), 0.0, 0.0) for i in range(50)] + [(49.0, float(j), 0.0) for j in range(1, 30)]
    assert simplify(line, 1.0) == [(0.0, 0.0, 0.0), (49.0, 0.0, 0.0), (49.0, 29.0, 0.0)]
