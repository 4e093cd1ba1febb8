"""flyaq.validate: the examples are valid; rules report every problem at once and only real problems."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from flyaq.validate import summarize, validate_mission
from flyaq.workspace import Workspace

ROOT = Path(__file__).resolve().parent.parent
SOLAR = ROOT / "examples" / "extensions" / "solar"
EXAMPLES = {
    "public_event": (ROOT / "examples/public_event/mission.xmi", ()),
    "search_then_sweep": (ROOT / "examples/search_then_sweep/mission.xmi", ()),
    "volume_inspection": (ROOT / "examples/volume_inspection/mission.xmi", ()),
    "solar": (SOLAR / "mission.xmi", (SOLAR,)),
}
SUMMARIES = {
    "public_event": "mission 'public_event': 3 drones, 2 tasks, 2 no-fly zones, 1 obstacle",
    "search_then_sweep": "mission 'search_then_sweep': 2 drones, 3 tasks, 1 no-fly zone, 1 obstacle",
    "volume_inspection": "mission 'volume_inspection': 2 drones, 1 task, 0 no-fly zones, 1 obstacle",
    "solar": "mission 'solar_plant': 2 drones, 2 tasks, 1 no-fly zone, 0 obstacles",
}


def _builder_module():
    spec = importlib.util.spec_from_file_location("make_invalid", ROOT / "tests/data/invalid/make_invalid.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


MAKE = _builder_module()


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_examples_are_valid(name):
    path, exts = EXAMPLES[name]
    ws = Workspace(extension_dirs=exts)
    mission = ws.load_mission(path)
    assert validate_mission(ws, mission) == []
    assert summarize(mission) == SUMMARIES[name]


def test_cli_prints_the_summary():
    r = subprocess.run([sys.executable, "-m", "flyaq", "validate", str(EXAMPLES["search_then_sweep"][0])],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "valid: " + SUMMARIES["search_then_sweep"] in r.stdout


def _base():
    b = MAKE.Builder()
    mission, parts = b.base()
    return b, mission, parts


def test_all_problems_are_reported_at_once():
    b, m, o = _base()
    o["d2"].name = "d1"                                   # duplicate name
    o["silo"].volume.height = -1.0                        # negative height
    o["C"].drones.append(o["d2"])                         # point task with two drones
    o["quad"].cruiseSpeed = 0.0                           # model number
    m.safety.ceiling = 22.0                               # fieldB flies at 25 m, mast at 30 m
    problems = validate_mission(b.ws, m)
    text = "\n".join(problems)
    for fragment in ("duplicate drone name 'd1'", "height must be positive", "a point task needs exactly one drone",
                     "'cruiseSpeed' must be positive", "PhotoGridTask 'fieldB': flies at 25.0 m, above the ceiling",
                     "BasicTask 'mast': flies at 30.0 m, above the ceiling"):
        assert fragment in text, text
    assert all("\n" not in p for p in problems)
    assert len(problems) == len(set(problems))


def test_separation_is_measured_in_metres():
    b, m, o = _base()
    o["d2"].home = b.coord(4.9, 0.0)
    assert any("less than minSeparation" in p for p in validate_mission(b.ws, m))
    o["d2"].home = b.coord(5.2, 0.0)
    o["d3"].home = b.coord(15.0, 0.0)
    assert validate_mission(b.ws, m) == []


def test_no_fly_zone_that_only_notches_an_area_is_allowed():
    b, m, o = _base()
    # a strip reaching into fieldA from its south edge, stopping 20 m short of the north edge
    m.context.noFlyZones.append(b.mk("mml", "NoFlyZone", name="ditch", base=b.rect(-170, 90, -150, 180)))
    assert validate_mission(b.ws, m) == []
    m.context.noFlyZones[-1].base = b.rect(-170, 90, -150, 210)  # now it crosses the field: flown in 2 pieces
    assert validate_mission(b.ws, m) == []


def test_obstacle_below_the_task_altitude_does_not_cut():
    b, m, o = _base()
    # fieldB flies at 25 m; a 10 m hedge across it is flown over
    m.context.obstacles.append(b.mk("mml", "Obstacle", name="hedge", volume=b.mk(
        "mml", "Volume", base=b.rect(250, 90, 255, 210), height=10.0)))
    assert validate_mission(b.ws, m) == []


def test_sequential_tasks_may_share_a_drone():
    b, m, o = _base()
    o["C"].drones.clear()
    o["C"].drones.append(o["d1"])        # d1: fieldA, then (after the join) mast
    assert validate_mission(b.ws, m) == []


def test_generated_initial_and_final_tasks_may_be_absent():
    b, m, o = _base()
    g = o["graph"]
    g.tasks.remove(o["start"])
    g.tasks.remove(o["end"])
    for dep in list(g.dependencies):
        if dep.eClass.name in ("Fork", "Sequencing"):
            g.dependencies.remove(dep)
    assert validate_mission(b.ws, m) == []


def test_subclass_of_a_listed_capability_counts(tmp_path):
    b, m, o = _base()
    o["quad"].capabilities.clear()
    o["quad"].capabilities.append("Action")              # every action subclasses mml::Action
    assert validate_mission(b.ws, m) == []


def test_a_failing_mapping_is_a_problem_not_a_crash(tmp_path):
    ext = tmp_path / "broken"
    ext.mkdir()
    (ext / "extension.py").write_text(
        "from flyaq.extensions import Extension\n"
        "extension = Extension('broken')\n"
        "@extension.maps_task('PhotoGridTask')\n"
        "def pgt(task):\n"
        "    raise RuntimeError('no idea')\n")
    b = MAKE.Builder([ext])
    m, o = b.base()
    problems = validate_mission(b.ws, m)
    assert any("PhotoGridTask 'fieldB': its PhotoGridTask mapping failed: no idea" in p for p in problems), problems


def test_never_crashes_on_a_missing_feature():
    """Unsetting any feature of (one element of each class of) the base mission gives problems, never an exception."""
    b = MAKE.Builder()
    m, _ = b.base()
    seen, targets = set(), []
    for i, obj in enumerate([m, *m.eAllContents()]):
        if obj.eClass.name not in seen:
            seen.add(obj.eClass.name)
            targets.append((i, [f.name for f in obj.eClass.eAllStructuralFeatures()]))
    runs = 0
    for i, features in targets:
        for name in features:
            m, _ = b.base()
            obj = [m, *m.eAllContents()][i]
            feat = obj.eClass.findEStructuralFeature(name)
            if feat.many:
                obj.eGet(feat).clear()
            else:
                obj.eSet(feat, None)
            problems = validate_mission(b.ws, m)
            summarize(m)
            assert all(isinstance(p, str) and "\n" not in p for p in problems)
            runs += 1
    assert runs > 40
