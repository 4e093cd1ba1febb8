"""trace.xmi refers to the elements of mission.xmi and mission.qbl.xmi by real cross-document references (hrefs):
loaded in a fresh ResourceSet, every one resolves to an element of the right file, the very element the engine's
trace named, and there is one link per rule application."""

import os
from pathlib import Path

import pytest
from pyecore.ecore import EProxy

import flyaq.transform as T
from flyaq.engine.trace import Trace
from flyaq.errors import FlyaqError
from flyaq.workspace import Workspace

ROOT = Path(__file__).resolve().parent.parent
SOLAR = ROOT / "examples" / "extensions" / "solar"
EXAMPLES = [(p, ()) for p in sorted(ROOT.glob("examples/*/mission.xmi"))] + [(SOLAR / "mission.xmi", (SOLAR,))]
IDS = [p.parent.name for p, _ in EXAMPLES]


@pytest.fixture()
def engine_traces(monkeypatch):
    """What each transform's engine trace held, as (rule, source fragments, target fragments) per link: the
    elements under the mission and under the QBL, found here by their roots (not by the code under test)."""
    seen = []
    real = Trace.to_model

    def recording(self, ms, transformation, source_root, target_root):
        def fragments(objs, root):
            return [o.eURIFragment() for o in objs if hasattr(o, "eClass") and o.eRoot() is root]

        seen.append([(link.rule, fragments(link.sources, source_root),
                      fragments(link.targets.values(), target_root)) for link in self.links])
        return real(self, ms, transformation, source_root, target_root)

    monkeypatch.setattr(Trace, "to_model", recording)
    return seen


def resolved(obj, expected_file: Path):
    """``obj`` resolved (touching a proxy loads its file), checked to be an element of ``expected_file``."""
    assert obj.eClass is not None  # resolves a proxy, raises for a dangling one
    assert not (type(obj) is EProxy and not obj.resolved)
    assert os.path.samefile(obj.eResource.uri.normalize(), expected_file), (obj, obj.eResource.uri.plain)
    return obj


def check_trace(out: Path, exts, expected_links):
    """Load ``out/trace.xmi`` in a fresh ResourceSet and resolve every reference; returns the loaded trace."""
    trace = Workspace(extension_dirs=exts).load(out / "trace.xmi")
    assert len(trace.links) == len(expected_links)
    for link, (rule, sources, targets) in zip(trace.links, expected_links):
        assert link.rule == rule
        # the href of each element points at the position the engine's element has in the file written
        assert [resolved(s, out / "mission.xmi").eURIFragment() for s in link.sources] == sources, rule
        assert [resolved(t, out / "mission.qbl.xmi").eURIFragment() for t in link.targets] == targets, rule
    return trace


@pytest.mark.parametrize("path,exts", EXAMPLES, ids=IDS)
def test_every_trace_reference_resolves_to_the_elements_the_engine_traced(path, exts, tmp_path, engine_traces):
    out = tmp_path / "plan"
    T.transform(Workspace(extension_dirs=exts), path, out, scripts=False)
    (expected,) = engine_traces
    text = (out / "trace.xmi").read_text()
    assert 'href="mission.xmi#//@swarm/@drones.0"' in text and 'href="mission.qbl.xmi#//@behaviours.0' in text
    trace = check_trace(out, exts, expected)
    assert all(link.sources or link.targets for link in trace.links)
    by_rule = {}
    for link in trace.links:
        by_rule.setdefault(link.rule, []).append(link)
    # the elements resolved are the ones the rules read and made
    (top,) = by_rule["Mission2BehaviourModel"]
    assert top.targets[0].mission == top.sources[0].name
    assert len(by_rule["DroneTasks"]) == len(top.sources[0].swarm.drones)
    for link in by_rule["DroneTasks"]:
        drone, dbs = link.targets
        # (a resolved reference is pyecore's proxy object wrapping the element: compared by position)
        assert drone.name == link.sources[0].name and dbs.drone.eURIFragment() == drone.eURIFragment()
    for link in by_rule.get("Done", []):
        task, drone = link.sources
        assert link.targets[0].name == f"done({task.name},{drone.name})"
    # the literals of a unique lazy rule are a key, not strings posing as references
    for link in by_rule["Action2Action"]:
        assert link.key.endswith(("instant", "start", "stop")) and link.targets[0].eClass.name == "Action"


def test_trace_of_a_qbl_written_by_a_forked_child_names_the_same_elements(tmp_path, engine_traces, monkeypatch):
    mission = ROOT / "examples" / "public_event" / "mission.xmi"
    T.transform(Workspace(), mission, tmp_path / "here", scripts=False)
    monkeypatch.setattr(T, "BACKGROUND_SAVE_MIN_ELEMENTS", 0)
    monkeypatch.setattr(T, "can_fork", lambda: True)
    jobs = []
    real = T.save_in_background
    monkeypatch.setattr(T, "save_in_background", lambda *a: jobs.append(real(*a)) or jobs[-1])
    T.transform(Workspace(), mission, tmp_path / "bg", scripts=False)
    assert any(p.name == "mission.qbl.xmi" for job in jobs for p in job.paths)
    for name in ("trace.xmi", "mission.qbl.xmi"):
        assert (tmp_path / "bg" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name
    check_trace(tmp_path / "bg", (), engine_traces[1])


def test_a_trace_reference_to_no_element_is_a_one_line_error(tmp_path):
    out = tmp_path / "plan"
    T.transform(Workspace(), ROOT / "examples" / "public_event" / "mission.xmi", out, scripts=False)
    text = (out / "trace.xmi").read_text()
    (out / "trace.xmi").write_text(text.replace('href="mission.xmi#//@swarm/@drones.0"',
                                                'href="mission.xmi#//@swarm/@drones.9"', 1))
    with pytest.raises(FlyaqError) as info:
        Workspace().load(out / "trace.xmi")
    assert "sources" in str(info.value) and "\n" not in str(info.value).strip()


def test_any_reference_to_another_file_is_written_by_the_fast_writer_as_pyecore_writes_it(tmp_path, monkeypatch):
    """The generic loop of the fast writer (the path of every element when the shape cache is off) writes a
    single-valued reference into another file, beside references inside the file, with pyecore's bytes."""
    from flyaq.models import writer

    ws = Workspace()
    mk = ws.models.create
    other = ws.models.create("mml", "Mission", name="other", swarm=mk("mml", "Swarm", models=[
        mk("mml", "DroneModel", name="q", maxSideLength=0.5, cruiseSpeed=8, climbRate=3, endurance=600)]))
    ws.models.save(other, tmp_path / "sub" / "other.xmi")
    local = mk("mml", "DroneModel", name="l", maxSideLength=0.5, cruiseSpeed=8, climbRate=3, endurance=600)
    drones = [mk("mml", "Drone", name=f"d{i}", model=m, home=mk("mml", "Coordinate", longitude=1, latitude=2))
              for i, m in enumerate((other.swarm.models[0], local))]
    mission = mk("mml", "Mission", name="m", swarm=mk("mml", "Swarm", models=[local], drones=drones))
    monkeypatch.setattr(writer, "_MAX_SHAPES", 0)
    res = ws.models.new_resource(tmp_path / "m.xmi")
    res.append(mission)
    fast = writer.fast_xmi_bytes(res)
    monkeypatch.setattr(writer, "FAST_XMI", False)
    ws.models.save(mission, tmp_path / "m.xmi")
    assert fast == (tmp_path / "m.xmi").read_bytes()
    assert b'<model href="sub/other.xmi#//@swarm/@models.0" xsi:type="mml:DroneModel"/>' in fast
    assert b'model="//@swarm/@models.0"' in fast
