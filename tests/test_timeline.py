"""flyaq timeline: planned bars from the plan's estimated times (message waits included) and flown bars from the
runtime's state events and the telemetry."""

import csv

import click
import pytest
from click.testing import CliRunner

from flyaq.errors import FlyaqError
from flyaq.export import load_plan_data, plan_data
from flyaq.export.cli import register
from flyaq.export.timeline import flown_bars, planned_bars, write_timeline
from flyaq.planfolder import csv_stamp, plan_digest
from flyaq.transform import transform
from flyaq.workspace import Workspace

from helpers import EXAMPLES


@pytest.fixture(scope="module")
def sts(tmp_path_factory):
    ws = Workspace()
    folder = tmp_path_factory.mktemp("sts")
    transform(ws, EXAMPLES / "search_then_sweep" / "mission.xmi", folder, scripts=False)
    return ws, folder


def test_planned_bars_follow_the_behaviour(sts):
    ws, folder = sts
    plan = load_plan_data(ws, folder)
    bars = planned_bars(plan)
    for d in plan.drones:
        mine = [b for b in bars if b.drone == d.name]
        cats = [b.category for b in mine]
        assert cats[0] == "take-off" and cats[-1] == "landing" and "return" in cats
        assert [b.label for b in mine if b.category == "task"] == d.summary.tasks
        assert mine[-1].end == pytest.approx(d.summary.time)
        assert all(a.end == pytest.approx(b.start) for a, b in zip(mine, mine[1:]))


def test_waiting_for_a_slow_drone_shows(sts):
    ws, folder = sts
    mission = ws.load_mission(folder / "mission.xmi")
    qbl = ws.load(folder / "mission.qbl.xmi")
    # d2 gets a slow model of its own: d1 has to wait for d2's done at the valley
    slow = ws.models.create("mml", "DroneModel", name="slow", cruiseSpeed=2.0, climbRate=2.5)
    mission.swarm.models.append(slow)
    next(d for d in mission.swarm.drones if d.name == "d2").model = slow
    plan = plan_data(ws, mission, qbl)
    waits = [b for b in planned_bars(plan) if b.category == "waiting"]
    assert [b.drone for b in waits] == ["d1"]
    assert waits[0].end - waits[0].start == pytest.approx(plan.drone("d1").summary.waiting)
    assert waits[0].label.startswith("wait done(search east meadow,d2)")


def _flight(plan, folder, t0=1000.0, scale=1.1):
    stamp = csv_stamp(plan_digest(folder)) if plan_digest(folder) else ""  # the flight of this very plan
    with open(folder / "events.csv", "w", newline="") as fh:
        fh.write(stamp)
        w = csv.writer(fh)
        w.writerow(["time", "drone", "kind", "detail", "latitude", "longitude", "altitude"])
        for d in plan.drones:
            for s in d.segments:
                detail = f"{s.state} (task {s.task})" if s.task else s.state
                w.writerow([t0 + s.start * scale, d.name, "state", detail, s.frm[1], s.frm[0], s.frm[2]])
            w.writerow([t0 + d.summary.time * scale, d.name, "state", "mission complete", "", "", ""])
    with open(folder / "telemetry.csv", "w", newline="") as fh:
        fh.write(stamp)
        w = csv.writer(fh)
        w.writerow(["time", "drone", "latitude", "longitude", "altitude", "heading", "groundspeed", "mode",
                    "armed", "battery"])
        for d in plan.drones:
            for s in d.segments:
                w.writerow([t0 + s.end * scale, d.name, s.to[1], s.to[0], s.to[2], 0, 5, "GUIDED", 1, 80])


def test_flown_bars_from_state_events(sts, tmp_path):
    ws, folder = sts
    plan = load_plan_data(ws, folder)
    _flight(plan, tmp_path)
    flown = flown_bars(plan, tmp_path)
    planned = planned_bars(plan)
    for d in plan.drones:
        f = [b for b in flown if b.drone == d.name]
        p = [b for b in planned if b.drone == d.name]
        assert [b.label for b in f] == [b.label for b in p]
        assert [b.start for b in f] == pytest.approx([b.start * 1.1 for b in p], abs=1e-3)
        assert f[-1].end == pytest.approx(d.summary.time * 1.1, abs=1e-3)
    with pytest.raises(FlyaqError, match="no telemetry.csv or events.csv"):
        flown_bars(plan, tmp_path / "empty")


def test_timeline_command(sts, tmp_path):
    ws, folder = sts
    plan = load_plan_data(ws, folder)
    _flight(plan, folder)
    grp = click.Group()
    register(grp)
    res = CliRunner().invoke(grp, ["timeline", str(folder), "--telemetry", "-o", str(tmp_path / "t.png")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = write_timeline(plan, tmp_path / "plain.png")
    assert out.stat().st_size > 10000
