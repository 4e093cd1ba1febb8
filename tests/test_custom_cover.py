"""A Cover stage registered from outside the package (examples/custom_cover/cross_lanes.py) plans the public event
without touching the core: it gets the option it declared and the default fix-ups, and the plan passes
``flyaq check``."""

import importlib.util
import shutil

from shapely.geometry import LineString

from helpers import EXAMPLES
from helpers.cli import run_cli

from flyaq.geometry import registry
from flyaq.geometry.stages import DEFAULT_POST, DEFAULT_PRE
from flyaq.planning import plan_mission
from flyaq.transform import complete_graph, transform

PUBLIC_EVENT = EXAMPLES / "public_event" / "mission.xmi"


def _load_example():
    spec = importlib.util.spec_from_file_location("cross_lanes", EXAMPLES / "custom_cover" / "cross_lanes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # registers "cross-lanes"
    return module


def _plan(ws, cover):
    mission = ws.load_mission(PUBLIC_EVENT)
    complete_graph(ws, mission)
    return plan_mission(ws, mission, algorithms={"cover": cover})


def test_the_example_stage_gets_its_option_and_the_default_fixups(ws, monkeypatch):
    example = _load_example()
    calls = []
    real = example.cover

    def spy(start, zone, d, **kw):
        calls.append(kw)
        return real(start, zone, d, **kw)
    monkeypatch.setattr(example, "cover", spy)
    plan = _plan(ws, "cross-lanes")
    assert plan.fixups["cover"] == {"pre": ("trim_sliver_strips",),
                                    "post": ("push_off_cuts", "route_entry_inside", "follow_line_bends")}
    assert plan.fixups["cover"]["post"] == tuple(f.__name__ for f in DEFAULT_POST["cover"])
    assert plan.fixups["cover"]["pre"] == tuple(f.__name__ for f in DEFAULT_PRE["cover"])
    # the divided square's two parts were swept across the lane direction the planner gave (declared option)
    divided = [kw["lane_angle"] for kw in calls if kw.get("lane_angle") is not None]
    assert len(divided) == 2 and divided[0] == divided[1]
    # the road of d3 got its bends back from follow_line_bends: rows that are not points of interest
    road = [leg for dp in plan.drones.values() for leg in dp.legs if isinstance(leg.part, LineString)]
    assert road and any(not p for leg in road for p in leg.poi)


def test_the_example_stage_plans_a_safe_plan_unlike_the_default(ws, tmp_path, example_plans):
    _load_example()
    out, ref = tmp_path / "cross", tmp_path / "default"
    transform(ws, PUBLIC_EVENT, out, algorithms={"cover": "cross-lanes"}, scripts=False)
    shutil.copytree(example_plans("public_event"), ref)  # the default stages: the session's one transform
    assert (out / "cover.xmi").read_bytes() != (ref / "cover.xmi").read_bytes()
    assert 'algorithm="cross-lanes"' in (out / "cover.xmi").read_text()
    checked = run_cli("check", out)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "plan is safe" in checked.stdout


def test_a_stage_registered_without_fixups_gets_none(ws):
    example = _load_example()
    registry.register("cover", "cross-lanes-raw", accepts={"lane_angle"}, pre=(), post=())(example.cross_lanes)
    plan = _plan(ws, "cross-lanes-raw")
    assert plan.fixups["cover"] == {"pre": (), "post": ()}
    for dp in plan.drones.values():
        for leg in dp.legs:
            assert leg.poi.all()  # no entry route, no bends: every row is one Cover gave
