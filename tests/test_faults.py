"""Faults in simulated flights: a drone script killed mid-mission, a MAVLink link that drops for seconds."""

from __future__ import annotations

import csv

import pytest

from flyaq.simulate import parse_scenario, simulate
from helpers.flights import check_flight, read_csv

pytestmark = pytest.mark.slow


def events(out):
    return read_csv(out / "events.csv")


def last_rows(out):
    last = {}
    for r in read_csv(out / "telemetry.csv"):
        last[r["drone"]] = r
    return last


def first(evs, drone, pred):
    return next((e for e in evs if e["drone"] == drone and pred(e)), None)


def test_killed_script_is_reported_and_every_drone_lands(plan_factory):  # noqa: F811
    out = plan_factory("join")
    # a scenario's times count from the common mission start (flyaq.simulate.commonstart): 15 s after it d2 flies
    # its task east (7-24 s after the start), before its done message, however long the scripts took to set up
    kill_at = 15.0
    sc = parse_scenario({"faults": [{"kind": "kill", "drone": "d2", "time": kill_at}],
                         "timeouts": {"hover_timeout_s": 40}}, ["d1", "d2"])
    res = simulate(out, speedup=10.0, scenario=sc, timeout=1500.0)
    assert res.code == 1
    codes = {d.name: d.code for d in res.drones}
    assert codes["d2"] < 0 and codes["d1"] == 3  # killed; d1 ended by its hover failsafe
    evs = events(out)
    # the ground station noticed the dead script and brought its vehicle home along the path it flew (SmartRTL)
    dead = first(evs, "d2", lambda e: e["kind"] == "failsafe" and "script died" in e["detail"])
    start = first(evs, "ground", lambda e: e["detail"].startswith("mission start"))
    # at the kill's vehicle time: the clock stood still from the kill until the ground station had reacted
    assert dead is not None and float(dead["time"]) == pytest.approx(float(start["time"]) + kill_at, abs=0.0015)
    assert first(evs, "d2", lambda e: e["detail"].startswith("vehicle mode SMART_RTL")) is not None
    # d1 did not wait for d2's done message until its hover timeout: the ground station declared d2 lost, and d1
    # returned by its route (policy 'return'), reporting it
    lost = first(evs, "d1", lambda e: e["kind"] == "failsafe" and e["detail"].startswith("lost"))
    assert lost is not None and "done(east,d2)" in lost["detail"]
    assert first(evs, "d1", lambda e: e["kind"] == "failsafe" and e["detail"].startswith("hover")) is None
    assert first(evs, "ground", lambda e: "FAILSAFE lost" in e["detail"]) is not None
    for name, row in last_rows(out).items():  # both landed at home, disarmed
        assert row["armed"] == "0" and float(row["altitude"]) < 0.5, (name, row)
    code, text = check_flight(out)
    assert code == 1 and "failsafe" in text and "separation" not in text and "no-fly" not in text


def test_link_drop_holds_then_returns_by_its_route(plan_factory):  # noqa: F811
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
    # home by its route: the script's retrace, or the vehicle's own SmartRTL if its GCS failsafe came first
    rtl = first(evs, "d1", lambda e: e["detail"].startswith(("FAILSAFE retrace home", "FAILSAFE vehicle in SMART")))
    assert down and lost and hold and rtl
    t_down, t_lost, t_rtl = float(down["time"]), float(lost["time"]), float(rtl["time"])
    # the fault at t = 30 s fires 30 s after the common mission start, to the physics step (the clock stops there)
    start = first(evs, "ground", lambda e: e["detail"].startswith("mission start"))
    assert t_down == pytest.approx(float(start["time"]) + 30.0, abs=0.0015)
    # detected after heartbeat_loss_s (5 s, vehicle clock), the return after hold_before_rtl_s (3 s)
    assert 4.0 <= t_lost - t_down <= 6.5
    assert 2.8 <= t_rtl - t_lost <= 4.0
    modes = [e["detail"].split()[2] for e in evs if e["drone"] == "d1" and e["detail"].startswith("vehicle mode")
             and float(e["time"]) > t_down]
    assert modes[0] in ("LOITER", "SMART_RTL") and "RTL" not in modes, modes  # never RTL's straight line
    assert first(evs, "ground", lambda e: "FAILSAFE heartbeat" in e["detail"]) is not None
    assert {d.name: d.code for d in res.drones}["d1"] == 3
    for name, row in last_rows(out).items():
        assert row["armed"] == "0" and float(row["altitude"]) < 0.5, (name, row)
