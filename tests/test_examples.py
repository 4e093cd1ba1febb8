"""Every example end to end through the plan: transform, the independent check, and the generated scripts
(both template sets): they compile, pass pyflakes, and mirror their QBL behaviour call for call."""

import ast
import io

import pytest
from pyflakes.api import check as pyflakes_check
from pyflakes.reporter import Reporter

from helpers import EXAMPLES
from helpers.cli import run_cli

EXAMPLE_RUNS = {
    "public_event": (EXAMPLES / "public_event" / "mission.xmi", []),
    "search_then_sweep": (EXAMPLES / "search_then_sweep" / "mission.xmi", []),
    "volume_inspection": (EXAMPLES / "volume_inspection" / "mission.xmi", []),
    "solar": (EXAMPLES / "extensions" / "solar" / "mission.xmi", ["--extension", EXAMPLES / "extensions" / "solar"]),
}


@pytest.fixture(scope="module", params=sorted(EXAMPLE_RUNS))
def plan(request, tmp_path_factory):
    mission, ext = EXAMPLE_RUNS[request.param]
    out = tmp_path_factory.mktemp(request.param)
    r = run_cli("transform", mission, "-o", out, *ext)
    assert r.returncode == 0, r.stderr
    return request.param, out, ext


def test_every_example_validates(plan):
    name, _, ext = plan
    r = run_cli("validate", EXAMPLE_RUNS[name][0], *ext)
    assert r.returncode == 0 and "valid" in r.stdout, r.stderr


def test_every_plan_checks_safe(plan):
    name, out, ext = plan
    r = run_cli("check", out, *ext)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "plan is safe" in r.stdout


def _qbl_counts(out, ext):
    from flyaq.workspace import Workspace

    ws = Workspace(extension_dirs=[p for p in ext if not isinstance(p, str)])
    qbl = ws.load(out / "mission.qbl.xmi")
    counts = {}
    for dbs in qbl.behaviours:
        ops = [t.operation.eClass.name for t in dbs.transitions]
        photos = sum(1 for t in dbs.transitions if t.action is not None and t.action.phase.name == "instant"
                     and any(c.eClass.name == "MavCommand" and c.command in (203, 2000) for c in t.action.commands))
        counts[dbs.drone.name] = {
            "goto": ops.count("GoTo"), "takeoff": ops.count("TakeOff"), "land": ops.count("Land"),
            "hover": sum(1 for t in dbs.transitions if t.operation.eClass.name == "Hover"),
            "notify": ops.count("Notify"), "head_to": ops.count("HeadTo"),
            "actions": sum(1 for t in dbs.transitions if t.action is not None), "photos": photos,
        }
    return counts


def _calls(tree, attr):
    return [c for c in ast.walk(tree) if isinstance(c, ast.Call) and isinstance(c.func, ast.Attribute)
            and c.func.attr == attr]


def _flakes(path):
    out = io.StringIO()
    n = pyflakes_check(path.read_text(), str(path), Reporter(out, out))
    return n, out.getvalue()


def test_pymavlink_scripts_compile_pass_pyflakes_and_mirror_the_qbl(plan):
    name, out, ext = plan
    import json

    swarm = json.loads((out / "swarm.json").read_text())
    counts = _qbl_counts(out, ext)
    assert sorted(d["name"] for d in swarm["drones"]) == sorted(counts)
    for d in swarm["drones"]:
        path = out / "scripts" / f"{d['id']}.py"
        src = path.read_text()
        compile(src, str(path), "exec")
        n, text = _flakes(path)
        assert n == 0, text
        tree = ast.parse(src)
        c = counts[d["name"]]
        # one goto (or, a fluid GoTo of a straight run, fly_through) call per QBL GoTo, one photo per instantaneous
        # photo action, the waits and the notifies
        assert len(_calls(tree, "goto")) + len(_calls(tree, "fly_through")) == c["goto"], d["name"]
        assert len(_calls(tree, "takeoff")) == c["takeoff"] == 1
        assert len(_calls(tree, "land")) == c["land"] == 1
        assert len(_calls(tree, "notify")) == c["notify"] >= 1
        assert len(_calls(tree, "head_to")) == c["head_to"]
        assert len(_calls(tree, "action")) == c["actions"]
        photo_calls = [a for a in _calls(tree, "action") if ast.literal_eval(a.args[1]) == "instant"
                       and any(cmd[0] == "mav" and cmd[1] in (203, 2000) for cmd in ast.literal_eval(a.args[2]))]
        assert len(photo_calls) == c["photos"]
        waits = len(_calls(tree, "hover")) + 2 * len(_calls(tree, "hover_any"))
        assert waits == c["hover"]


def test_dronekit_scripts_compile_and_pass_pyflakes(plan, tmp_path):
    import shutil

    name, out, ext = plan
    copy = tmp_path / "plan"
    shutil.copytree(out, copy)
    r = run_cli("generate", copy, "--flavor", "dronekit")
    assert r.returncode == 0, r.stderr
    for path in (copy / "scripts").glob("*.py"):
        compile(path.read_text(), str(path), "exec")
        n, text = _flakes(path)
        assert n == 0, text
    assert "from dronekit import" in next(p for p in (copy / "scripts").glob("*.py")
                                          if p.name != "flyaq_runtime.py").read_text()


def test_public_event_square_split_in_two_equal_parts_and_road_photos_every_200_m(tmp_path):
    from flyaq.workspace import Workspace

    out = tmp_path / "pe"
    assert run_cli("transform", EXAMPLES / "public_event" / "mission.xmi", "-o", out).returncode == 0
    ws = Workspace()
    div = ws.load(out / "divide.xmi")
    pgt = next(m for m in div.mappings if m.input.task == "PGT")
    areas = [p.area for p in pgt.output.parts]
    assert sorted(p.drone for p in pgt.output.parts) == ["d1", "d2"]
    assert abs(areas[0] - areas[1]) / (sum(areas) / 2) <= 0.02
    assert all(p.openEdges for p in pgt.output.parts)
    cov = ws.load(out / "cover.xmi")
    for drone in ("d1", "d2"):
        pts = next(m.output.points for m in cov.mappings if m.input.drone == drone and m.input.task == "PGT")
        assert len(pts) > 20
    rt = next(m for m in cov.mappings if m.input.task == "RT")
    photos = [p for p in rt.output.points if p.pointOfInterest]
    assert len(photos) == 6  # 820 m of road: at 0, 200, 400, 600 and 800 m, and its far end (both ends included)
    assert rt.input.resolution == 200.0
