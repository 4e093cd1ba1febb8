"""The survey statistics of a zone in pieces: the zone's whole area, the area the drones fly and the area dropped
(pieces no drone can fly), each shown on its own; a zone flown whole shows its area alone."""

from __future__ import annotations

import pytest

from flyaq.export.stats import pieces_of_folder, pieces_of_plan, plan_statistics, statistics_lines
from flyaq.transform import transform
from flyaq.workspace import Workspace
from helpers.cli import run_cli
from helpers.missions import Builder


def _field(ws, wall: bool):
    """A 100 x 60 m field, one drone; with ``wall``, a 40 m wall near its south edge whose buffer (2.5 m) leaves
    a strip 0.4 m wide (40 m², narrower than the drone: dropped) and takes y 0.4-10.5 m out of the field."""
    b = Builder(ws, "sliver" if wall else "whole")
    d = b.drone("d1", 0.0, -20.0)
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    task = b.task("survey", b.rect(0.0, 0.0, 100.0, 60.0, 20.0), b.sweep(20.0), [d], b.photo())
    b.mission.graph.tasks.insert(0, start)
    b.mission.graph.tasks.append(end)
    b.seq(start, task)
    b.seq(task, end)
    if wall:
        b.mission.context.obstacles.append(b.mk("mml", "Obstacle", name="wall", volume=b.mk(
            "mml", "Volume", base=b.rect(-10.0, 2.9, 110.0, 8.0), height=40.0)))
    return b


def test_a_zone_in_pieces_shows_its_flyable_and_dropped_area_apart(tmp_path):
    ws = Workspace()
    b = _field(ws, wall=True)
    path = b.save(tmp_path / "sliver.xmi")
    result = transform(ws, path, tmp_path / "plan", scripts=False)
    from_plan = pieces_of_plan(result.plan)["survey"]
    from_folder = pieces_of_folder(tmp_path / "plan")["survey"]
    # 100 m x (60 - 10.5) m flyable (the buffer is over-approximated by its chords: a little less), 40 m² dropped
    assert from_plan["flyable"] == pytest.approx(4950.0, rel=0.01)
    assert from_plan["dropped"] == pytest.approx(40.0, abs=0.05)
    assert from_folder == pytest.approx(from_plan, abs=0.01)  # the Divide model and the manifest say the same
    stats = plan_statistics(Workspace(), tmp_path / "plan")
    survey = stats["tasks"][0]
    assert survey["area"] == pytest.approx(6000.0, rel=0.001)  # the zone as drawn
    assert survey["flyable"] == pytest.approx(from_plan["flyable"], abs=0.01)
    assert survey["dropped"] == pytest.approx(40.0, abs=0.05)
    line = next(x for x in statistics_lines(stats) if x.startswith("task survey"))
    assert f"area 6,000 m² (flyable {survey['flyable']:,.0f} m², dropped 40.0 m²)," in line, line
    # flyaq transform prints the same line
    r = run_cli("transform", path, "-o", tmp_path / "cli", "--no-scripts", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert " ".join(line.split()) in " ".join(r.stdout.split()), r.stdout  # the console wraps long lines


def test_a_zone_flown_whole_shows_its_area_alone(tmp_path):
    ws = Workspace()
    path = _field(ws, wall=False).save(tmp_path / "whole.xmi")
    transform(ws, path, tmp_path / "plan", scripts=False)
    stats = plan_statistics(Workspace(), tmp_path / "plan")
    survey = stats["tasks"][0]
    assert survey["flyable"] is None and survey["dropped"] is None
    line = next(x for x in statistics_lines(stats) if x.startswith("task survey"))
    assert line.startswith("task survey: area 6,000 m², ") and "flyable" not in line, line
