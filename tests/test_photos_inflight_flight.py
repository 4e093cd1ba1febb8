"""Photos in flight, flown (issue 16 item 2, the scripts' side): the lanes of a photo grid are flown through as
straight runs and every photo is taken by position while the drone moves, within 1.0 m (3D) of its planned point,
at 4x, 10x and 40x on the vehicle clock, by both script kinds; the flight's own check (``flyaq check --telemetry``)
judges coverage on the photos taken and refuses a photo moved 3 m off its point.

The mission: one drone, a 40 x 30 m PhotoGridTask on a 10 m grid (three lanes of four photos, two turns), flown
at 5 m/s; its photo GoTos are fluid (helpers.inflight, what the planner writes for photos in flight).
"""

from __future__ import annotations

import ast
import csv
import re

import pytest

from flyaq.simulate import simulate
from flyaq.workspace import Workspace
from helpers.flights import check_flight
from helpers.inflight import fluid_photos, grid_plan
from helpers.shared import made_once, shared_root

BOUND = 1.0  # m, 3D: the contract's bound for a photo taken in flight


@pytest.fixture(scope="module")
def grid_template(tmp_path_factory):
    return made_once(shared_root(tmp_path_factory, "inflight-plans"), "grid", grid_plan)


def _plan(tmp_path, template, flavor):
    import shutil

    out = tmp_path / "plan"
    shutil.copytree(template, out, symlinks=True)
    fluid_photos(out, flavor=flavor)
    return out


def _rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def _fly_and_check(out, speedup):
    res = simulate(out, speedup=speedup, timeout=600.0)
    assert res.code == 0, res.problems
    code, text = check_flight(out)
    from flyaq.check.telemetry import check_telemetry

    got = check_telemetry(Workspace(), out)
    return code, text, got


def test_the_scripts_fly_lanes_through_and_photograph_in_flight(tmp_path, grid_template):
    """Generated, not flown: the lane points are flown through toward the lane's end, each photo taken in flight."""
    out = _plan(tmp_path, grid_template, "pymavlink")
    tree = ast.parse((out / "scripts" / "d1.py").read_text())
    passes = [c for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "attr", "") == "fly_through"]
    photos = [c for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "attr", "") == "action"]
    assert len(passes) >= 12 and len(photos) == 12
    assert all(any(k.arg == "in_flight" and k.value.value is True for k in c.keywords) for c in photos)
    # inside a lane the vehicle is commanded toward the lane's last point, not to the point itself
    toward = [ast.literal_eval(k.value) for c in passes for k in c.keywords if k.arg == "toward"]
    points = [tuple(ast.literal_eval(a) for a in c.args[:3]) for c in passes]
    inside = [t for t, p in zip(toward, points) if t != p]
    assert len(inside) >= 6 and len(set(inside)) == 3


@pytest.mark.slow
@pytest.mark.parametrize("speedup,flavor", [(4.0, "pymavlink"), (10.0, "dronekit"), (40.0, "pymavlink"),
                                            (40.0, "dronekit")])
def test_photos_in_flight_within_a_metre_of_their_points(tmp_path, grid_template, speedup, flavor):
    out = _plan(tmp_path, grid_template, flavor)
    code, text, got = _fly_and_check(out, speedup)
    assert code == 0, text
    assert got.photos == (12, 12)
    assert max(got.photo_offsets) <= BOUND, got.photo_offsets
    assert got.coverage["grid"][0] >= 0.995
    # exactly one camera command per photo: one photo event per planned point, none on the way
    events = _rows(out / "events.csv")
    assert sum(1 for e in events if e["kind"] == "photo") == 12
    # taken while moving: the telemetry sample nearest each photo shows the drone at speed, not stopped
    track = [(float(r["time"]), float(r["groundspeed"])) for r in _rows(out / "telemetry.csv") if r["drone"] == "d1"]
    at_photo = sorted(min(track, key=lambda s: abs(s[0] - float(e["time"])))[1] for e in events
                      if e["kind"] == "photo")
    assert at_photo[len(at_photo) // 2] > 2.5, at_photo


@pytest.mark.slow
def test_photos_taken_hovering_keep_today_s_rule(tmp_path, grid_template):
    """The same grid with its photo GoTos stopping (a hover task): every photo within 0.5 m, the drone stopped."""
    out = tmp_path / "plan"
    import shutil

    shutil.copytree(grid_template, out, symlinks=True)
    fluid_photos(out, fluid=False)
    code, text, got = _fly_and_check(out, 40.0)
    assert code == 0, text
    assert got.photos == (12, 12) and max(got.photo_offsets) <= 0.5, got.photo_offsets
    assert "fly_through" not in (out / "scripts" / "d1.py").read_text()


@pytest.mark.slow
def test_a_photo_moved_three_metres_fails_the_flight_check(tmp_path, grid_template):
    out = _plan(tmp_path, grid_template, "pymavlink")
    code, text, _ = _fly_and_check(out, 40.0)
    assert code == 0, text
    lines = (out / "events.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    rows = list(csv.reader(lines[header:]))
    cols = rows[0]
    k = next(i for i, r in enumerate(rows) if r[cols.index("kind")] == "photo" and i > 3)
    lat = float(rows[k][cols.index("latitude")])
    rows[k][cols.index("latitude")] = f"{lat + 3.0 / 111_320.0:.8f}"  # 3 m north
    with open(out / "events.csv", "w", encoding="utf-8", newline="") as fh:
        fh.writelines(lines[:header])
        csv.writer(fh, lineterminator="\n").writerows(rows)
    code, text = check_flight(out)
    assert code == 1
    far = [float(x) for x in re.findall(r"taken (\d+\.\d+) m from its point \(at most 1 m\)", text)]
    assert len(far) == 1 and 2.0 < far[0] < 4.0, text
    # a photo that was never taken leaves its cell uncovered: the coverage judged on the photos falls below the plan's
    gone = next(i for i, r in enumerate(rows) if r[cols.index("kind")] == "photo" and i != k)
    with open(out / "events.csv", "w", encoding="utf-8", newline="") as fh:
        fh.writelines(lines[:header])
        csv.writer(fh, lineterminator="\n").writerows(rows[:gone] + rows[gone + 1:])
    code, text = check_flight(out)
    assert code == 1
    got = re.findall(r"task grid: the photo positions cover (\d+\.\d+) % \(the planned photo points 100\.00 %", text)
    assert len(got) == 1 and float(got[0]) < 99.5, text
