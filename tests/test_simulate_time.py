"""Time under a speed-up: the same mission flown at two speed-ups gives the same events on the vehicle clock.

Only the vehicle clock is compared (the events' times, the run's vehicle seconds): wall time depends on the load
of the machine; how fast a simulation runs is measured by benchmarks/simulate.py. Here 10x and 40x (issue 15's
three speed-ups with tests/test_vehicle_energy.py's 4x and 40x; the 4x run took 16 s of the test's 20)."""

from __future__ import annotations

import pytest

from flyaq.simulate import simulate
from helpers.flights import read_csv

pytestmark = pytest.mark.slow


def script_events(out, drone="d1"):
    rows = [r for r in read_csv(out / "events.csv") if r["drone"] == drone]
    seq = [(r["kind"], r["detail"]) for r in rows if r["kind"] in ("state", "sent") and
           not r["detail"].startswith(("vehicle", "script"))]
    times = [float(r["time"]) for r in rows if r["kind"] == "state" and not r["detail"].startswith("vehicle")]
    photos = sum(1 for r in rows if r["kind"] == "photo")
    return seq, times[-1] - times[0], photos


def test_two_speedups_give_the_same_flight(plan_factory):
    out = plan_factory("spread", 1, length=20.0)
    res = simulate(out, speedup=10.0, timeout=600.0)
    assert res.code == 0, res.problems
    slow_seq, slow_dur, slow_photos = script_events(out)
    res = simulate(out, speedup=40.0, timeout=600.0)
    assert res.code == 0, res.problems
    fast_seq, fast_dur, fast_photos = script_events(out)
    assert fast_seq == slow_seq and len(slow_seq) > 5
    assert abs(fast_dur - slow_dur) <= 0.15 * slow_dur, (slow_dur, fast_dur)
    # the same photos at both speed-ups (this replaces real_time_factor > 10, a wall-clock ratio that a loaded
    # machine failed: the speed itself is benchmarks/simulate.py's table)
    assert fast_photos == slow_photos
