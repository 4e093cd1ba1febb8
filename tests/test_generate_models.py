"""QBL fixtures built with ModelSet().create, and generation tests over them (structure of the scripts)."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from flyaq.errors import FlyaqError
from flyaq.generate import build, generate
from flyaq.resources import ModelSet
from helpers.qbl import Q, build_mission, calls, flakes


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("gen")
    paths = generate(build_mission(), out)
    return out, paths


def test_files_written(generated):
    out, paths = generated
    names = sorted(p.name for p in paths)
    assert names == ["d1.py", "d2.py", "flyaq_runtime.py", "swarm.json"]
    assert not list(out.rglob("*.tmp"))


def test_scripts_compile_and_pass_pyflakes(generated):
    out, _ = generated
    for p in (out / "scripts").glob("*.py"):
        compile(p.read_text(), str(p), "exec")
        n, text = flakes(p)
        assert n == 0, text


def test_structure_matches_the_qbl_model(generated):
    out, _ = generated
    tree = ast.parse((out / "scripts" / "d1.py").read_text())
    gotos = calls(tree, "goto")
    assert len(gotos) == 7  # approach 3 + cover 2 + home 2
    fluid = [next(k.value.value for k in c.keywords if k.arg == "fluid") for c in gotos]
    assert fluid == [True, True, False, False, False, True, False]
    assert [ast.literal_eval(c.args[0]) for c in gotos][:3] == [44.001, 44.002, 44.002]
    actions = calls(tree, "action")
    photos = [a for a in actions if any(c[0] == "mav" and c[1] == 203 for c in ast.literal_eval(a.args[2]))]
    assert len(photos) == 2
    assert [ast.literal_eval(a.args[1]) for a in photos] == ["instant", "instant"]
    assert len(calls(tree, "takeoff")) == 1 and len(calls(tree, "land")) == 1
    assert len(calls(tree, "head_to")) == 1
    (hover,) = calls(tree, "hover")
    assert ast.literal_eval(hover.args[0]) == ["done_T0_d2"]
    (choice,) = calls(tree, "hover_any")
    assert ast.literal_eval(choice.args[0]) == [["m"], ["m_prime"]]
    (notify,) = calls(tree, "notify")
    assert ast.literal_eval(notify.args[0]) == ["d2"] and ast.literal_eval(notify.args[1]) == "done_PGT_d1"
    assert next(k.value.value for k in notify.keywords if k.arg == "ground") is True
    guards = [ast.literal_eval(c.args[0]) for c in calls(tree, "guard")]
    assert guards.count(("not", ("found", "tg"))) == 6  # op and action guards of the three cover transitions
    # one function per state, each registered
    funcs = [f.name for f in tree.body if isinstance(f, ast.FunctionDef) and f.name.startswith("state_")]
    assert funcs == [f"state_{i}" for i in range(14)]


def test_choice_returns_to_first_cover_state_or_goes_on(generated):
    out, _ = generated
    tree = ast.parse((out / "scripts" / "d1.py").read_text())
    fn = next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == "state_8")
    returns = [ast.literal_eval(r.value) for r in sorted((r for r in ast.walk(fn) if isinstance(r, ast.Return)),
                                                         key=lambda r: r.lineno)]
    assert returns == [5, 9]


def test_comments_tie_blocks_to_task_and_state(generated):
    out, _ = generated
    text = (out / "scripts" / "d1.py").read_text()
    assert "# QBL state vc1 | MML task PGT | phase task" in text


def test_swarm_json(generated):
    import json

    out, _ = generated
    data = json.loads((out / "swarm.json").read_text())
    assert data["ground_station"]["endpoint"] == "127.0.0.1:7099"
    assert [(d["id"], d["connect"], d["sysid"], d["endpoint"]) for d in data["drones"]] == [
        ("d1", "tcp:127.0.0.1:5760", 1, "127.0.0.1:7100"), ("d2", "tcp:127.0.0.1:5770", 2, "127.0.0.1:7101")]
    for k in ("heartbeat_loss_s", "hover_timeout_s", "acceptance_radius_m"):
        assert data["timeouts"][k] > 0


def test_help_explains_options(generated):
    out, _ = generated
    r = subprocess.run([sys.executable, str(out / "scripts" / "d1.py"), "--help"], capture_output=True, text=True,
                       timeout=60, cwd=out)
    assert r.returncode == 0, r.stderr
    assert "--connect" in r.stdout and "--swarm" in r.stdout and "5760" in r.stdout


def test_dronekit_flavor(tmp_path):
    paths = generate(build_mission(), tmp_path, flavor="dronekit")
    d1 = tmp_path / "scripts" / "d1.py"
    text = d1.read_text()
    assert "from dronekit import connect, VehicleMode, LocationGlobalRelative" in text
    n, out = flakes(d1)
    assert n == 0, out
    tree = ast.parse(text)
    # the plan's 7 GoTos, plus the one the failsafe return flies its retrace with and the guided target of a
    # straight run flown through (send_target), both in script.py.j2
    assert len(calls(tree, "simple_goto")) == 7 + 2
    assert len(calls(tree, "simple_takeoff")) == 1
    assert len(paths) == 4


def test_bad_models_are_one_line_errors():
    q = Q()
    s0, s1 = q("State", name="a"), q("State", name="b")
    d = q("Drone", name="x", home=q.coord(0.0, 0.0))
    dbs = q("DroneBehaviourSpecification", drone=d, states=[s0, s1], initialState=s0, finalState=s1,
            transitions=[q.t(s0, q("GoTo", position=q.coord(float("nan"), 0.0)), s1)])
    with pytest.raises(FlyaqError, match="latitude is not finite"):
        build(q("BehaviourModel", drones=[d], behaviours=[dbs]))
    dbs2 = q("DroneBehaviourSpecification", drone=d, states=[s0, s1], initialState=s0, finalState=s1)
    with pytest.raises(FlyaqError, match="no outgoing transition"):
        build(q("BehaviourModel", drones=[d], behaviours=[dbs2]))


def test_generate_dir_roundtrip(tmp_path):
    from flyaq.generate import generate_dir

    root = build_mission()
    ModelSet().save(root, tmp_path / "mission.qbl.xmi")
    paths = generate_dir(tmp_path)
    assert (tmp_path / "scripts" / "d1.py") in paths and (tmp_path / "swarm.json").exists()
    assert len(calls(ast.parse((tmp_path / "scripts" / "d1.py").read_text()), "goto")) == 7
