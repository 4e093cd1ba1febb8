"""Faults in simulated flights: a drone script killed mid-mission, a MAVLink link that drops for seconds."""

from __future__ import annotations

import csv

import pytest

from flyaq.simulate import parse_scenario, simulate
from test_simulate import check_flight, plan_factory  # noqa: F401  (fixture)

pytestmark = pytest.mark.slow


def events(out):
    with open(out / "events.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def last_rows(out):
    last = {}
    with open(out / "telemetry.csv", newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            last[r["drone"]] = r
    return last


def first(evs, drone, pred):
    return next((e for e in evs if e["drone"] == drone and pred(e)), None)


def test_killed_script_is_reported_and_every_drone_lands(plan_factory):  # noqa: F811
    out = plan_factory("join")
    sc = parse_scenario({"faults": [{"kind": "kill", "drone": "d2", "time": 25}],
                         "timeouts": {"hover_timeout_s": 40}}, ["d1", "d2"])
    res = simulate(out, speedup=25.0, scenario=sc, timeout=1500.0)
    assert res.code == 1
    codes = {d.name: d.code for d in res.drones}
    assert codes["d2"] < 0 and codes["d1"] == 3  # killed; d1 ended by its hover failsafe
    evs = events(out)
    # the ground station noticed the dead script and brought its vehicle home
    dead = first(evs, "d2", lambda e: e["kind"] == "failsafe" and "script died" in e["detail"])
    assert dead is not None and float(dead["time"]) >= 25.0
    assert first(evs, "d2", lambda e: e["detail"].startswith("vehicle mode RTL")) is not None
    # d1 waited for d2's done message until its hover timeout (40 s of vehicle time), reported, and returned
    hover = first(evs, "d1", lambda e: e["kind"] == "failsafe" and e["detail"].startswith("hover"))
    assert hover is not None and "done(east,d2)" in hover["detail"]
    assert first(evs, "ground", lambda e: "FAILSAFE hover" in e["detail"]) is not None
    waited_since = first(evs, "d1", lambda e: e["kind"] == "state" and e["detail"].startswith("s") and
                         float(e["time"]) < float(hover["time"]) - 35)
    assert waited_since is not None
    for name, row in last_rows(out).items():  # both landed at home, disarmed
        assert row["armed"] == "0" and float(row["altitude"]) < 0.5, (name, row)
    code, text = check_flight(out)
    assert code == 1 and "failsafe" in text and "separation" not in text and "no-fly" not in text


def test_link_drop_holds_then_returns_to_launch(plan_factory):  # noqa: F811
    out = plan_factory("join")
    # the link comes back during the hold (heartbeat loss after 5 s, hold 3 s), so the vehicle can obey it
    sc = parse_scenario({"faults": [{"kind": "link", "drone": "d1", "time": 30, "duration": 6.5}],
                         "timeouts": {"hover_timeout_s": 40}}, ["d1", "d2"])
    res = simulate(out, speedup=10.0, scenario=sc, timeout=1500.0)
    assert res.code == 1
    evs = events(out)
    down = first(evs, "d1", lambda e: e["detail"].startswith("fault: link down"))
    lost = first(evs, "d1", lambda e: e["kind"] == "failsafe" and e["detail"].startswith("heartbeat"))
    hold = first(evs, "d1", lambda e: e["detail"].startswith("FAILSAFE hold"))
    rtl = first(evs, "d1", lambda e: e["detail"] == "FAILSAFE RTL")
    assert down and lost and hold and rtl
    t_down, t_lost, t_rtl = float(down["time"]), float(lost["time"]), float(rtl["time"])
    # detected after heartbeat_loss_s (5 s, vehicle clock), RTL after hold_before_rtl_s (3 s)
    assert 4.0 <= t_lost - t_down <= 6.5
    assert 2.8 <= t_rtl - t_lost <= 4.0
    modes = [e["detail"].split()[2] for e in evs if e["drone"] == "d1" and e["detail"].startswith("vehicle mode")
             and float(e["time"]) > t_down]
    assert modes[:2] == ["LOITER", "RTL"], modes
    assert first(evs, "ground", lambda e: "FAILSAFE heartbeat" in e["detail"]) is not None
    assert {d.name: d.code for d in res.drones}["d1"] == 3
    for name, row in last_rows(out).items():
        assert row["armed"] == "0" and float(row["altitude"]) < 0.5, (name, row)
