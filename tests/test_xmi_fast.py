"""The fast XMI writer (flyaq.models.writer.fast_xmi_bytes) writes exactly the bytes pyecore's XMIResource.save writes,
for every model ``flyaq transform`` writes from every example, and leaves what it does not cover to pyecore."""

import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flyaq.models import writer
from flyaq.workspace import Workspace

from helpers import REPO as ROOT
from helpers.xmi import BUNDLED_MISSIONS as EXAMPLES, output_models, save_both


@pytest.mark.parametrize("path,exts", EXAMPLES, ids=[p.parent.name for p, _ in EXAMPLES])
def test_fast_writer_is_byte_identical_to_pyecore_on_every_output(path, exts, tmp_path, monkeypatch):
    ws, models = output_models(path, exts)
    # twice: the first save of a kind of model learns its namespace map, the second builds under it directly
    for round_ in range(2):
        for name, root in models.items():
            slow, fast, taken = save_both(ws.models, root, tmp_path, f"{round_}_{name}", monkeypatch)
            assert taken, name
            assert fast == slow, name
    # what the fast writer wrote loads back to the same model
    again = Workspace(extension_dirs=exts)
    qbl = again.load(tmp_path / "1_mission.qbl.xmi")
    assert len(list(qbl.eAllContents())) == len(list(models["mission.qbl"].eAllContents()))


def test_fast_writer_covers_special_characters_and_emptied_features(tmp_path, monkeypatch):
    ws = Workspace()
    mk = ws.models.create
    model = mk("mml", "DroneModel", name='quad <"&\'>\n\tmodel ü', maxSideLength=0.5, cruiseSpeed=8,
               climbRate=3, endurance=600, capabilities=["Take Photo", "RecordVideo", 'a&b <c> "d"\r\te\n'])  # a space: one element each
    d1 = mk("mml", "Drone", name="d&1", model=model, home=mk("mml", "Coordinate", longitude=0, latitude=0))
    d2 = mk("mml", "Drone", name="d2", model=model, home=mk("mml", "Coordinate", longitude=1e-9, latitude=-0.0))
    mission = mk("mml", "Mission", name="m", swarm=mk("mml", "Swarm", models=[model], drones=[d1, d2]))
    mission.context = mk("mml", "Context")
    mission.context.obstacles.append(mk("mml", "Obstacle", name="o"))
    mission.context.obstacles.clear()  # an emptied list is not written
    d2.model = None  # nor a reference set back to None
    slow, fast, taken = save_both(ws.models, mission, tmp_path, "special", monkeypatch)
    assert taken
    assert fast == slow
    assert b"<capabilities>Take Photo</capabilities>" in fast


def test_what_the_fast_writer_does_not_cover_is_left_to_pyecore(tmp_path, monkeypatch):
    ws = Workspace()
    mk = ws.models.create
    # two roots in one file
    a, b = mk("trace", "TraceModel", transformation="a"), mk("trace", "TraceModel", transformation="b")
    slow, fast, taken = save_both(ws.models, a, tmp_path, "two_roots", monkeypatch, extra_roots=(b,))
    assert not taken and fast == slow
    # a reference to an element of another resource
    shutil.copy(ROOT / "examples/public_event/mission.xmi", tmp_path / "mission.xmi")
    other = ws.load_mission(tmp_path / "mission.xmi")
    model = other.swarm.models[0]
    drone = mk("mml", "Drone", name="x", model=model, home=mk("mml", "Coordinate", longitude=1, latitude=2))
    mission = mk("mml", "Mission", name="m", swarm=mk("mml", "Swarm", drones=[drone]))
    slow, fast, taken = save_both(ws.models, mission, tmp_path, "crossref", monkeypatch)
    assert not taken and fast == slow
    assert b'href="mission.xmi#//@swarm/@models.0"' in fast


@pytest.fixture(scope="module")
def shared_models():
    """One ModelSet for every example of the property below (a new one is 0.25 s of metamodel loading, most of an
    example's time): each example builds a mission of its own, saved as the one root of its own resource."""
    return Workspace().models


# as many examples as the profile in force (tests/conftest.py: 100 in "ci", 500 in "deep")
@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.text(max_size=12), capability=st.text(max_size=12))
def test_any_string_is_written_as_pyecore_writes_it_or_refused_by_both(name, capability, shared_models, tmp_path,
                                                                       monkeypatch):
    models = shared_models
    mk = models.create
    model = mk("mml", "DroneModel", name=name, maxSideLength=0.5, cruiseSpeed=8, climbRate=3, endurance=600,
               capabilities=[capability, "x"])
    mission = mk("mml", "Mission", name=name, swarm=mk("mml", "Swarm", models=[model]))
    try:
        slow, fast, taken = save_both(models, mission, tmp_path, "any", monkeypatch)
    except ValueError:  # a character XML cannot hold: pyecore's lxml refuses it, and so does the fast writer
        monkeypatch.setattr(writer, "FAST_XMI", True)
        with pytest.raises(ValueError):
            models.save(mission, tmp_path / "any.fast.xmi")
        assert not (tmp_path / "any.fast.xmi").exists()
        return
    assert fast == slow
