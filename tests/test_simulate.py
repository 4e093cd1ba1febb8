"""flyaq simulate: scenario files, the CLI, every example flown end to end and checked (flyaq check --telemetry)."""

from __future__ import annotations

import json

import click
import pytest
from click.testing import CliRunner

from flyaq.errors import FlyaqError
from flyaq.simulate import parse_scenario, simulate
from flyaq.simulate.cli import register
from helpers import EXAMPLES
from helpers.flights import check_flight, read_csv


# ------------------------------------------------------------------------------------------------ scenarios
def test_scenario_parses_messages_targets_faults_timeouts():
    sc = parse_scenario({"messages": [{"time": 50, "name": "m_prime"}, {"time": 10, "name": "m", "drones": ["d1"]},
                                      {"time": 20, "kind": "found", "target": "hiker"}],
                         "targets": [{"name": "hiker", "latitude": 44.0, "longitude": 11.0}],
                         "faults": [{"kind": "kill", "drone": "d2", "time": 5},
                                    {"kind": "link", "drone": "d1", "time": 3, "duration": 4}],
                         "timeouts": {"hover_timeout_s": 30}}, drones=["d1", "d2"])
    assert [m.name for m in sc.messages] == ["m", "found", "m_prime"]  # sorted by time
    assert sc.messages[0].drones == ["d1"] and sc.messages[1].kind == "found"
    assert sc.targets[0].latitude == 44.0
    assert [(f.kind, f.drone, f.duration) for f in sc.faults] == [("kill", "d2", 0.0), ("link", "d1", 4.0)]
    assert sc.timeouts == {"hover_timeout_s": 30.0}


@pytest.mark.parametrize("bad, words", [
    ({"faults": [{"kind": "kill", "drone": "d9", "time": 1}]}, "no drone 'd9'"),
    ({"faults": [{"kind": "link", "drone": "d1", "time": 1}]}, "duration"),
    ({"faults": [{"kind": "melt", "drone": "d1", "time": 1}]}, "kind"),
    ({"messages": [{"time": -1, "name": "m"}]}, ">= 0"),
    ({"messages": [{"time": 1}]}, "name"),
    ({"targets": [{"name": "x", "latitude": 100, "longitude": 0}]}, "latitude"),
    ({"wind": 3}, "unknown key"),
    ([], "object"),
])
def test_scenario_rejects_bad_input_in_one_line(bad, words):
    with pytest.raises(FlyaqError, match=words):
        parse_scenario(bad, drones=["d1", "d2"])


def test_simulate_refuses_a_folder_without_a_plan(tmp_path):
    with pytest.raises(FlyaqError, match="swarm.json"):
        simulate(tmp_path)


def test_connect_needs_one_endpoint_per_drone(plan_factory):
    plan = plan_factory("spread", 2)
    with pytest.raises(FlyaqError, match="one endpoint per drone"):
        simulate(plan, connect=["tcp:127.0.0.1:5760"])


def test_register_adds_simulate_and_demo():
    group = click.Group("flyaq")
    register(group)
    assert {"simulate", "demo"} <= set(group.commands)
    out = CliRunner().invoke(group, ["simulate", "--help"])
    assert out.exit_code == 0 and "--scenario" in out.output and "--connect" in out.output


# ------------------------------------------------------------------------------------------------ flights
def _transform(mission, out, extension=None, flavor=None):
    # in a process of its own, as a user runs it: in the suite's process, state other tests leave behind changed
    # the public event's plan once (134 photo points instead of 135)
    from helpers.cli import run_cli

    args = ["transform", mission, "-o", out, "--flavor", flavor or "pymavlink"]
    r = run_cli(*args, *(["--extension", extension] if extension else []))
    assert r.returncode == 0, r.stderr[-2000:]


@pytest.mark.slow
@pytest.mark.parametrize("example, extension", [
    ("search_then_sweep", None),
    ("volume_inspection", None),
    ("extensions/solar", "extensions/solar"),
])
def test_every_example_flies_and_its_flight_checks_clean(tmp_path, example, extension):
    # the public event is flown by test_demo.py
    ext = EXAMPLES / extension if extension else None
    out = tmp_path / "plan"
    _transform(EXAMPLES / example / "mission.xmi", out, ext)
    # 80x: the scripts run in lock step with the vehicle clock, so these flights give the same events and photos
    # as at 40x (search_then_sweep 132/132, volume_inspection 168/168, checked clean both ways) in about half the
    # wall time. The DroneKit flight below stays at 40x: DroneKit's listeners are late on wall time.
    res = simulate(out, speedup=80.0, timeout=3000.0)
    assert res.code == 0, (res.problems, (out / "sim" / "d1.log").read_text()[-2000:])
    assert all(d.code == 0 and d.landed and not d.armed for d in res.drones)
    code, text = check_flight(out, ext)
    assert code == 0 and "flight is safe" in text, text[-3000:]
    events = read_csv(out / "events.csv")
    kinds = {e["kind"] for e in events}
    assert {"photo", "sent", "received", "state"} <= kinds and "failsafe" not in kinds
    for d in res.drones:  # every script reached its final state; the ground station got every done message
        assert any(e["drone"] == d.name and e["detail"] == "mission complete" for e in events)
    swarm = json.loads((out / "swarm.json").read_text())
    done = [e for e in events if e["drone"] == "ground" and e["kind"] == "received" and e["detail"].startswith("done")]
    assert len(done) >= len(swarm["drones"])


@pytest.mark.slow
def test_the_dronekit_flavour_flies_the_public_event_and_checks_clean(tmp_path):
    """The DroneKit scripts (simple_takeoff, simple_goto, VehicleMode through dronekit's own connection) fly the
    same plan as the pymavlink ones: every drone lands, every photo is taken, the flight checks clean."""
    out = tmp_path / "plan"
    _transform(EXAMPLES / "public_event" / "mission.xmi", out, flavor="dronekit")
    assert "from dronekit import connect" in (out / "scripts" / "d1.py").read_text()
    res = simulate(out, speedup=40.0, timeout=3000.0)
    assert res.code == 0, (res.problems, (out / "sim" / "d1.log").read_text()[-2000:])
    assert all(d.code == 0 and d.landed and not d.armed for d in res.drones)
    code, text = check_flight(out)
    assert code == 0 and "flight is safe" in text and "photos 135/135" in text, text[-3000:]


@pytest.mark.slow
def test_scripts_start_in_batches_each_once_the_previous_one_is_connected(plan_factory, monkeypatch):
    """Many scripts started at once starve the connected ones of CPU (heartbeat-loss failsafes before take-off):
    they start a batch at a time, the next once the previous is connected; every drone still flies."""
    import time

    import flyaq.simulate.run as run

    monkeypatch.setattr(run, "START_BATCH_PER_CORE", 1)
    monkeypatch.setattr("flyaq.background.usable_cores", lambda: 2)  # batches of two, whatever the machine
    starts = []  # (wall time, drone) of every script started, and whether every earlier script was connected
    real = run._Run._start_due_scripts

    def recording(self):
        before = {d.name for d in self.drones if d.proc is not None}
        real(self)
        new = [d for d in self.drones if d.proc is not None and d.name not in before]
        if new:
            connected = all(d.link.connected or d.proc.poll() is not None
                            for d in self.drones if d.name in before)
            starts.append((time.monotonic(), [d.name for d in new], connected))
    monkeypatch.setattr(run._Run, "_start_due_scripts", recording)
    out = plan_factory("spread", n=5)
    res = simulate(out, speedup=20.0, timeout=600.0)
    assert res.code == 0, res.problems
    assert [names for _, names, _ in starts] == [["d1", "d2"], ["d3", "d4"], ["d5"]]
    assert all(connected for _, _, connected in starts)
    code, text = check_flight(out)
    assert code == 0 and "flight is safe" in text, text[-3000:]


@pytest.mark.parametrize("speedup, scenario_timeouts, expected", [
    (10.0, {}, 5.0),  # 0.5 s of wall time at 10x: the configured 5 s already covers it
    (40.0, {}, 20.0),  # a 0.15 s stall of the simulator would be 6 s of silence: raised to 0.5 s of wall time
    (40.0, {"heartbeat_loss_s": 3.0}, 3.0),  # a scenario that sets it is obeyed as given
])
def test_scripts_heartbeat_timeout_covers_half_a_second_of_wall_time(plan_factory, speedup, scenario_timeouts,
                                                                     expected):
    from types import SimpleNamespace

    from flyaq.simulate.run import _Run
    from flyaq.simulate.scenario import parse_scenario

    out = plan_factory("join")
    sc = parse_scenario({"timeouts": scenario_timeouts}, ["d1", "d2"])
    run = _Run(out, speedup, sc, (), 60.0, 0.5, None, False, None)
    run.log_lines, run.live_active = [], False
    for d in run.drones:
        d.link = SimpleNamespace(endpoint="127.0.0.1:1")
    run.prepare()
    swarm = json.loads((out / "sim" / "swarm.json").read_text())
    assert swarm["timeouts"]["heartbeat_loss_s"] == expected
    assert (expected > 5.0) == any("heartbeat-loss timeout" in line for line in run.log_lines)
