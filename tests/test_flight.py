"""The one flight model (flyaq.flight): parameters from the drone model, transition times, the plan table, the
exports' speed commands, and flyaq check's timeline and energy rule (issue 15 items 1-3 and 11)."""

from __future__ import annotations

import math
import re

import pytest
from click.testing import CliRunner
from lxml import etree

from flyaq.cli import cli
from flyaq.errors import FlyaqError
from flyaq.flight import DroneParams, Step, landing_seconds, read_params, step_costs, trapezoid
from flyaq.flight.params import NUMBERS
from flyaq.simulate.synthetic import spread_mission
from flyaq.summary import summarize_qbl
from flyaq.transform import transform
from flyaq.workspace import Workspace


def _plan(tmp_path, *, speed=None, endurance=None, length=60.0, name="p"):
    ws = Workspace()
    mission = spread_mission(ws, 1, length=length)
    if speed is not None:
        mission.graph.tasks[1].speed = speed
    if endurance is not None:
        mission.swarm.models[0].endurance = endurance
    src = tmp_path / f"{name}.xmi"
    ws.models.save(mission, src)
    out = tmp_path / name
    return ws, transform(ws, src, out), out


# -- parameters and transition times -------------------------------------------------------------------------
def test_defaults_are_the_metamodels():
    cls = Workspace().models.mml.getEClassifier("DroneModel")
    for key in NUMBERS:
        assert getattr(DroneParams(), key) == float(cls.findEStructuralFeature(key).get_default_value()), key
    assert read_params(None, cls) == DroneParams()


def test_a_model_value_is_read_and_a_bad_one_names_the_model():
    ws = Workspace()
    cls = ws.models.mml.getEClassifier("DroneModel")
    model = ws.models.create("mml", "DroneModel", name="heavy", cruiseSpeed=8.0, endurance=600.0)
    p = read_params(model, cls)
    assert (p.cruiseSpeed, p.endurance, p.climbRate) == (8.0, 600.0, 2.5)
    model.acceleration = -1.0
    with pytest.raises(FlyaqError, match="drone model 'heavy': acceleration must be"):
        read_params(model, cls)


def test_transition_times_follow_the_vehicle():
    # 100 m at 5 m/s, 2.5 m/s/s: 2 s up, 18 s at speed, 2 s down
    assert trapezoid(100.0, 5.0, 2.5).seconds == pytest.approx(22.0)
    # entering at 3 m/s, stopping after 60 m: 0.8 s (3.2 m) up to 5 m/s, at 5 m/s, 2 s (5 m) braking
    prof = trapezoid(60.0, 5.0, 2.5, v_in=3.0)
    assert prof.peak == 5.0 and prof.seconds == pytest.approx(0.8 + (60.0 - 3.2 - 5.0) / 5.0 + 2.0)
    assert trapezoid(1.0, 5.0, 2.5, v_in=3.0).seconds == pytest.approx((3.0 - 2.0) / 2.5)  # brakes all the way
    # 25 m landing: 15 m at 1.5 m/s (1 m/s/s), then 10 m at 0.5 m/s
    assert landing_seconds(25.0, 1.5, 0.5) == pytest.approx(1.5 + 13.875 / 1.5 + 1.0 + 9.0 / 0.5)
    p = DroneParams()
    straight = [Step("TakeOff", climb=10.0), Step("GoTo", horizontal=50.0, bearing=0.0, speed=5.0, fluid=True),
                Step("GoTo", horizontal=50.0, bearing=0.0, speed=5.0)]
    turned = [straight[0], straight[1], Step("GoTo", horizontal=50.0, bearing=180.0, speed=5.0)]
    stop = [straight[0], Step("GoTo", horizontal=50.0, bearing=0.0, speed=5.0), straight[2]]
    t = [sum(c.seconds for c in step_costs(p, s)) for s in (straight, turned, stop)]
    # a fluid point straight on is passed at speed; a U-turn or a stop costs the braking and the acceleration
    assert t[0] < t[1] and t[0] < t[2]
    assert t[2] == pytest.approx(step_costs(p, straight)[0].seconds + 2 * 12.0)
    # a HeadTo turns at yawRate (within 5 degrees) from the heading of the last leg
    yaw = step_costs(p, [*stop, Step("HeadTo", heading=90.0)])[-1]
    assert yaw.seconds == pytest.approx((90.0 - 5.0) / 60.0)


def test_energy_follows_the_power_model():
    p = DroneParams(cruisePowerFactor=1.5, endurance=1000.0)
    hover = step_costs(p, [Step("TakeOff", climb=10.0), Step("Hover", hold=100.0)])
    assert hover[1].energy == pytest.approx(0.1)
    leg = step_costs(p, [Step("TakeOff", climb=10.0), Step("GoTo", horizontal=100.0, bearing=0.0, speed=5.0)])[1]
    assert leg.energy == pytest.approx((18 * 1.5 + 4 * 1.25) / 1000.0)
    # waiting on the ground (disarmed, before take-off) costs nothing
    assert step_costs(p, [Step("Hover", hold=50.0)])[0].energy == 0.0


# -- the plan table, the timeline and flyaq check agree -------------------------------------------------------
def test_plan_table_times_are_the_flight_models(tmp_path):
    ws, result, out = _plan(tmp_path)
    row = summarize_qbl(result.qbl, mission=result.mission)[0]
    segs = row.segments
    take = next(s for s in segs if s.op == "TakeOff")
    land = next(s for s in segs if s.op == "Land")
    # the synthetic model climbs at 3 m/s: 15 m with 1 m/s/s, the script going on at 95 %
    assert take.end - take.start == pytest.approx(3.0 + 2.0 + 3.0 - math.sqrt(2 * 0.75))
    assert land.end - land.start == pytest.approx(landing_seconds(land.frm[2], 1.5, 0.5))
    assert row.time == pytest.approx(segs[-1].end) and row.time == pytest.approx(sum(s.end - s.start for s in segs))
    # the check walks the plan in its own frame into the same model: the same end time
    res = CliRunner().invoke(cli, ["check", str(out)])
    assert res.exit_code == 0, res.output
    assert f"timeline: drone d1 ends at {row.time:.0f} s; battery at landing: " in res.output
    battery = 1.0 - row.time / 1500.0
    assert f"{100 * battery:.0f} % >= reserve 20 %" in res.output
    assert row.battery == pytest.approx(battery)


def _speeds(path):
    rows = [line.split("\t") for line in path.read_text().splitlines()[1:]]
    return [float(r[5]) for r in rows if int(r[3]) == 178 and float(r[4]) == 1.0]


def test_exports_command_the_models_and_the_tasks_speed(tmp_path):
    ws, _, out = _plan(tmp_path, speed=3.0)
    res = CliRunner().invoke(cli, ["export", str(out), "--format", "waypoints"])
    assert res.exit_code == 0, res.output
    # the task's 3 m/s in its states (approach, lane, return: as the scripts command it), cruise (8 m/s) after
    assert _speeds(out / "d1.waypoints") == [3.0, 8.0]
    ws, _, out = _plan(tmp_path, name="cruise")
    assert CliRunner().invoke(cli, ["export", str(out), "--format", "plan"]).exit_code == 0
    import json

    items = json.loads((out / "d1.plan").read_text())["mission"]["items"]
    speed = [i["params"][:2] for i in items if i["command"] == 178]
    assert speed == [[1, 8.0]]
    first_wp = next(k for k, i in enumerate(items) if i["command"] == 16)
    assert items[first_wp - 1]["command"] == 178


# -- flyaq check: energy, deadline; the planner refuses what does not fit -----------------------------------
def test_check_refuses_a_hand_edited_qbl_beyond_the_endurance(tmp_path):
    ws, _, out = _plan(tmp_path)
    qbl = out / "mission.qbl.xmi"
    tree = etree.parse(str(qbl))
    # the first approach point moved 12 km north: 24 km more at 8 m/s is far beyond 1500 s * (1 - 0.2)
    pos = tree.xpath("//operation[@*[local-name()='type']='qbl:GoTo']/position")[0]
    pos.set("latitude", str(float(pos.get("latitude")) + 12000.0 / 111320.0))
    tree.write(str(qbl))
    res = CliRunner().invoke(cli, ["check", str(out)])
    assert res.exit_code == 1, res.output
    line = next(ln for ln in res.output.splitlines() if ln.startswith("energy"))
    assert "drone d1" in line and "below its reserve of 20.0 %" in line and "lands with -" in line
    assert "short by" in line and "endurance 1500 s" in line


def test_deadline(tmp_path):
    ws, result, out = _plan(tmp_path)
    end = summarize_qbl(result.qbl, mission=result.mission)[0].time
    ok = CliRunner().invoke(cli, ["check", str(out), "--deadline", str(math.ceil(end) + 1)])
    assert ok.exit_code == 0, ok.output
    late = CliRunner().invoke(cli, ["check", str(out), "--deadline", "30"])
    assert late.exit_code == 1
    assert f"deadline  drone d1  state -  at -  ends at {end:.0f} s, after the deadline of 30 s" in late.output
    assert CliRunner().invoke(cli, ["check", str(out), "--deadline", "-5"]).exit_code == 2


def test_a_plan_below_its_reserve_is_never_written(tmp_path):
    with pytest.raises(FlyaqError) as err:
        _plan(tmp_path, endurance=60.0)
    msg = str(err.value)
    assert "\n" not in msg and "nothing written" in msg
    # refused by the planner (not even sorties fit: issue 15 item 4) or, as a backstop, by the self-check
    assert re.search(r"drone '?d1'?", msg) and "reserve of 20.0 %" in msg and "short by" in msg
    assert not (tmp_path / "p").exists()
