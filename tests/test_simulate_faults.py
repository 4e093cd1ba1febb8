"""flyaq simulate under faults: one run per plan folder, events in time order, safe failsafe returns (SmartRTL of
a killed script's vehicle, retrace of the scripts' failsafes), release of the drones waiting for a lost one, and
script processes that end with simulate (signals, SIGKILL)."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
from shapely.geometry import LineString

from flyaq import planfolder
from flyaq.simulate import parse_scenario, simulate
from helpers import EXAMPLES
from helpers.flights import check_flight

pytestmark = pytest.mark.slow


def rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def with_manifest(out):
    (out / planfolder.MANIFEST).write_text(json.dumps(planfolder.manifest_for(out)), encoding="utf-8")
    return planfolder.plan_digest(out)


def start_simulate(out, *args):
    return subprocess.Popen([sys.executable, "-m", "flyaq", "simulate", str(out), "--quiet", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(pred, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = pred()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError("condition not reached in time")


def airborne(out):
    try:
        return any(float(r["altitude"]) > 5.0 for r in rows(out / "telemetry.csv"))
    except (OSError, ValueError, KeyError):
        return False


def children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children", encoding="ascii") as fh:
            return [int(x) for x in fh.read().split()]
    except OSError:
        return []


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead: it only waits for its parent to read its status
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_second_run_of_a_folder_is_refused_and_events_are_in_time_order(plan_factory):  # noqa: F811
    out = plan_factory("spread", n=2)
    digest = with_manifest(out)
    first = start_simulate(out, "--speedup", 40)
    try:
        # both scripts have opened their event files (under load one may start after the other is airborne)
        wait_for(lambda: airborne(out) and len(list((out / "sim").glob("*.events"))) == 2)
        before = {p.name: p.stat().st_mtime_ns for p in (out / "sim").iterdir()}
        second = subprocess.run([sys.executable, "-m", "flyaq", "simulate", str(out), "--quiet"],
                                capture_output=True, text=True, timeout=60)
        assert second.returncode == 2, second.stderr
        assert second.stderr.startswith("error: ") and second.stderr.count("\n") == 1, second.stderr
        assert "another flyaq simulate" in second.stderr and str(first.pid) in second.stderr
        # the refused run touched nothing of the first one's (its run folder is still there, files unchanged
        # but for those the first run keeps appending to)
        after = {p.name: p.stat().st_mtime_ns for p in (out / "sim").iterdir()}
        assert set(after) == set(before)
        assert first.wait(timeout=120) == 0, first.stderr
    finally:
        if first.poll() is None:
            first.kill()
    for name in ("telemetry.csv", "events.csv"):
        assert planfolder.read_csv_stamp(out / name) == digest
    times = [float(e["time"]) for e in rows(out / "events.csv")]
    assert len(times) > 20 and times == sorted(times)
    # the lock is released with the run: the folder flies again
    assert simulate(out, speedup=40.0, timeout=600.0).code == 0


def test_the_public_event_with_a_killed_script_keeps_every_return_out_of_the_zones(tmp_path):
    """d1's script is killed 111 s after the mission start, when the straight line home crosses NF1: its vehicle
    retraces the flown path (SmartRTL) around NF1 and lands at home; d2 and d3 fly on; no flight crosses a zone;
    the run ends when the last drone lands, far before any timeout."""
    from flyaq.check.plan import load_plan
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    out = tmp_path / "plan"
    transform(ws, EXAMPLES / "public_event" / "mission.xmi", out)
    kill_at = 111.0  # after the common start (the scenario's times count from it)
    sc = parse_scenario({"faults": [{"kind": "kill", "drone": "d1", "time": kill_at}]}, ["d1", "d2", "d3"])
    res = simulate(out, speedup=40.0, scenario=sc, timeout=3000.0)
    codes = {d.name: d.code for d in res.drones}
    assert codes["d1"] < 0 and codes["d2"] == 0 and codes["d3"] == 0, (codes, res.problems)
    assert all(d.landed and not d.armed for d in res.drones)
    tel = rows(out / "telemetry.csv")
    start = next(float(e["time"]) for e in rows(out / "events.csv") if e["detail"].startswith("mission start"))
    kill_t = start + kill_at  # on the vehicle clock since boot, as the rows are
    d1 = [r for r in tel if r["drone"] == "d1"]
    after = [r for r in d1 if float(r["time"]) > kill_t + 2.0 and r["armed"] == "1"]
    assert after and {r["mode"] for r in after} == {"SMART_RTL"}
    # the straight line home from where the script died crosses NF1 (so RTL would have flown through it)
    plan = load_plan(ws, out)
    nf1 = next(z for z in plan.zones if z.name == "NF1")
    at_kill = min(d1, key=lambda r: abs(float(r["time"]) - kill_t))
    x, y = plan.frame.xy(float(at_kill["longitude"]), float(at_kill["latitude"]))
    home = plan.drones[plan.drone_index("d1")]
    assert LineString([(float(x), float(y)), home.home_xy]).distance(nf1.footprint) < home.r
    last = d1[-1]
    hx, hy = plan.frame.xy(float(last["longitude"]), float(last["latitude"]))
    assert math.hypot(hx - home.home_xy[0], hy - home.home_xy[1]) < 2.0  # landed at home
    code, text = check_flight(out)
    for zone_kind in ("no-fly", "obstacle", "separation"):
        assert not [line for line in text.splitlines() if line.startswith(zone_kind)], text[-3000:]
    assert res.vehicle_seconds < 700.0  # the flight takes about 600 s; no hover or run timeout was waited for


def test_a_lost_drone_releases_the_drone_waiting_for_it_at_once(plan_factory):  # noqa: F811
    """join: d1 waits for d2's done message before the shared line; d2's script is killed. The ground station
    declares d2 lost; d1 returns home (policy 'return', the default) the moment it reaches that wait, instead of
    hovering for its 400 s hover timeout; the run ends once both have landed."""
    out = plan_factory("join")
    # 15 s after the common start (fault times count from it): d2 flies its task east (7-24 s after the start
    # at 40x), before its done message; d1 is done with west at 22 s and waits for it
    kill_at = 15.0
    sc = parse_scenario({"faults": [{"kind": "kill", "drone": "d2", "time": kill_at}],
                         "timeouts": {"hover_timeout_s": 400}}, ["d1", "d2"])
    res = simulate(out, speedup=40.0, scenario=sc, timeout=3000.0)
    evs = rows(out / "events.csv")
    lost = [e for e in evs if e["drone"] == "ground" and e["detail"].startswith("lost d2")]
    start = next(e for e in evs if e["drone"] == "ground" and e["detail"].startswith("mission start"))
    kill = next(e for e in evs if e["drone"] == "d2" and e["detail"].startswith("fault: script killed"))
    # the simulator's clock stops at the fault's time (the common start + 25 s, both on the 0.05 s physics step)
    # and stands while the ground station kills, reaps and declares the script lost: the same vehicle time to the
    # millisecond the rows are written in, whatever the load (it was the ground station's next wall-time poll,
    # up to 27.15 s for a kill at 25 s from boot)
    assert float(kill["time"]) == pytest.approx(float(start["time"]) + kill_at, abs=0.0015)
    assert lost and lost[0]["time"] == kill["time"]
    fs = [e for e in evs if e["drone"] == "d1" and e["kind"] == "failsafe"]
    assert len(fs) == 1 and fs[0]["detail"].startswith("lost: drone d2 lost") and "done(east,d2)" in fs[0]["detail"]
    wait = [e for e in evs if e["drone"] == "d1" and e["kind"] == "state" and e["detail"].startswith("s")
            and float(e["time"]) <= float(fs[0]["time"])][-1]  # the Hover state d1 entered
    assert float(fs[0]["time"]) - float(wait["time"]) < 2.0  # released at once
    assert any(e["drone"] == "d1" and e["detail"].startswith("FAILSAFE retrace home") for e in evs)
    assert {d.name: d.code for d in res.drones} == {"d1": 3, "d2": -9}
    assert all(d.landed and not d.armed for d in res.drones)
    ended = res.vehicle_seconds
    assert ended - kill_at < 400.0, ended  # well before d1's hover timeout would have let it go


def test_continue_policy_treats_the_lost_drones_messages_as_received(plan_factory, tmp_path):  # noqa: F811
    from flyaq.simulate.synthetic import join_mission
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace()
    mission = join_mission(ws)
    mission.onDroneLost = ws.models.mml.getEClassifier("DroneLostPolicy").getEEnumLiteral("continue")
    src = tmp_path / "join-continue.xmi"
    ws.models.save(mission, src)
    out = tmp_path / "plan"
    transform(ws, src, out)
    sc = parse_scenario({"faults": [{"kind": "kill", "drone": "d2", "time": 15}],  # in its task east
                         "timeouts": {"hover_timeout_s": 400}}, ["d1", "d2"])
    res = simulate(out, speedup=40.0, scenario=sc, timeout=3000.0)
    evs = rows(out / "events.csv")
    assert any(e["drone"] == "d1" and e["detail"].startswith("released by the ground station: d2 lost") for e in evs)
    assert any(e["drone"] == "d1" and e["detail"] == "mission complete" for e in evs)
    assert {d.name: d.code for d in res.drones} == {"d1": 0, "d2": -9}
    assert not [e for e in evs if e["drone"] == "d1" and e["kind"] == "failsafe"]


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_lands_the_drones_and_exits_as_shells_expect(plan_factory, sig, status):  # noqa: F811
    out = plan_factory("spread", n=1)
    proc = start_simulate(out, "--speedup", 40)
    try:
        wait_for(lambda: airborne(out))
        proc.send_signal(sig)
        assert proc.wait(timeout=90) == status, proc.stderr.read()[-2000:]
    finally:
        if proc.poll() is None:
            proc.kill()
    last = {}
    for r in rows(out / "telemetry.csv"):
        last[r["drone"]] = r
    assert last and all(r["armed"] == "0" and float(r["altitude"]) < 0.5 for r in last.values()), last
    evs = rows(out / "events.csv")
    assert any(e["detail"].startswith("FAILSAFE retrace home") for e in evs)


def test_sigkill_of_simulate_leaves_no_script_running(plan_factory):  # noqa: F811
    out = plan_factory("spread", n=2)
    proc = start_simulate(out, "--speedup", 40)
    try:
        pids = wait_for(lambda: len(children(proc.pid)) == 2 and children(proc.pid))
        wait_for(lambda: airborne(out))
        proc.kill()
        proc.wait(timeout=10)
        end = time.monotonic() + 5.0
        while time.monotonic() < end and any(alive(p) for p in pids):
            time.sleep(0.1)
        assert not [p for p in pids if alive(p)]
    finally:
        if proc.poll() is None:
            proc.kill()
