"""flyaq check verifies the failsafe return routes: from every point of its plan, each drone's route back (the path
flown, backwards, then down at the take-off point) keeps out of every enlarged zone."""

from __future__ import annotations

import io

import pytest
from rich.console import Console

from flyaq.check.checker import run_check
from flyaq.check.plan import load_plan
from flyaq.check.returns import check_returns, return_legs
from helpers import EXAMPLES


def _plan(ws, tmp_path, example, extension=None):
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    ws = Workspace(extension_dirs=[EXAMPLES / extension] if extension else ())
    out = tmp_path / example.replace("/", "_")
    transform(ws, EXAMPLES / example / "mission.xmi", out, scripts=False)
    return ws, out


@pytest.mark.parametrize("example, extension", [("public_event", None), ("search_then_sweep", None),
                                                ("volume_inspection", None),
                                                ("extensions/solar", "extensions/solar")])
def test_every_bundled_example_has_safe_returns(ws, tmp_path, example, extension):
    ws, out = _plan(ws, tmp_path, example, extension)
    plan = load_plan(ws, out)
    violations, stats = check_returns(plan)
    assert violations == []
    # one leg per GoTo flown and one take-off column per drone at least
    assert stats["legs"] >= sum(1 for k in plan.segments.kind if k == "takeoff") + 1


def test_return_legs_retrace_the_gotos_backwards_and_end_down_the_take_off_column(ws, tmp_path):
    ws, out = _plan(ws, tmp_path, "public_event")
    plan = load_plan(ws, out)
    legs = return_legs(plan)
    seg = plan.segments
    for i in range(len(seg)):
        if seg.kind[i] == "goto" and seg.g0[i][2] > 0:
            back = (tuple(seg.g1[i]), tuple(seg.g0[i]))
            assert any((a, b) == back for d, _, a, b in legs if d == seg.drone[i])
    for d in plan.drones:
        k = plan.drone_index(d.name)
        downs = [(a, b) for j, _, a, b in legs if j == k and b[2] == 0.0 and a[:2] == b[:2]]
        assert downs and all(abs(b[0] - d.home[0]) < 1e-9 and abs(b[1] - d.home[1]) < 1e-9 for _, b in downs)


def test_a_hand_edited_plan_whose_return_crosses_a_no_fly_zone_is_reported(ws, tmp_path):
    """A waypoint of d3 moved by hand onto NF1's centre: the return from the states after it would retrace the
    leg through NF1; flyaq check reports it as a return-route violation (exit 1), naming the drone and state."""
    ws, out = _plan(ws, tmp_path, "public_event")
    plan = load_plan(ws, out)
    nf1 = next(z for z in plan.zones if z.name == "NF1")
    cx, cy = nf1.footprint.centroid.x, nf1.footprint.centroid.y
    lon, lat = plan.frame.lonlat(cx, cy)
    qbl = ws.load(out / "mission.qbl.xmi")
    d3 = next(b for b in qbl.behaviours if b.drone.name == "d3")
    gotos = [t for t in d3.transitions if t.operation.eClass.name == "GoTo"]
    moved = gotos[len(gotos) // 2]
    moved.operation.position.longitude = float(lon)
    moved.operation.position.latitude = float(lat)
    ws.models.save(qbl, out / "mission.qbl.xmi")
    buf = io.StringIO()
    code = run_check(ws, out, console=Console(file=buf, width=400))
    text = buf.getvalue()
    returns = [line for line in text.splitlines() if line.startswith("return")]
    assert code == 1 and returns, text[-3000:]
    assert all("drone d3" in line for line in returns) and any("NF1" in line for line in returns), returns
    assert "the failsafe return from" in returns[0]
