"""Time under a speed-up: the same mission flown at two speed-ups gives the same events on the vehicle clock."""

from __future__ import annotations

import csv

import pytest

from flyaq.simulate import simulate

pytestmark = pytest.mark.slow


def script_events(out, drone="d1"):
    with open(out / "events.csv", newline="", encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(fh) if r["drone"] == drone]
    seq = [(r["kind"], r["detail"]) for r in rows if r["kind"] in ("state", "sent") and
           not r["detail"].startswith(("vehicle", "script"))]
    times = [float(r["time"]) for r in rows if r["kind"] == "state" and not r["detail"].startswith("vehicle")]
    photos = sum(1 for r in rows if r["kind"] == "photo")
    return seq, times[-1] - times[0], photos


def test_two_speedups_give_the_same_flight(plan_factory):  # noqa: F811
    out = plan_factory("spread", 1, length=20.0)
    res = simulate(out, speedup=4.0, timeout=600.0)
    assert res.code == 0, res.problems
    slow_seq, slow_dur, _ = script_events(out)
    res = simulate(out, speedup=25.0, timeout=600.0)
    assert res.code == 0, res.problems
    fast_seq, fast_dur, _ = script_events(out)
    assert fast_seq == slow_seq and len(slow_seq) > 5
    assert abs(fast_dur - slow_dur) <= 0.15 * slow_dur, (slow_dur, fast_dur)
    assert res.real_time_factor > 10
