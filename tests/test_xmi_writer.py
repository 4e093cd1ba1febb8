"""The fast XMI writer's specialised element writers (flyaq.models.writersteps.writer_source): they write the bytes of
the generic loop (and so of pyecore) whatever order and subset of features an element has set, no metamodel name is
ever compiled, their caches stay bounded, and they unset emptied features as the generic loop does."""

from pathlib import Path

import pytest
from pyecore.ecore import EAttribute, EClass, EInt, EPackage, EReference, EString
from pyecore.resources import URI, ResourceSet

import flyaq
from flyaq.models import writer, writersteps
from flyaq.transform import build_models
from flyaq.workspace import Workspace

ROOT = Path(__file__).resolve().parent.parent


def fast_bytes(root, path, monkeypatch, generic):
    """The fast writer's bytes for ``root``; ``generic``: every element through the generic loop."""
    with monkeypatch.context() as m:
        if generic:
            m.setattr(writer, "_MAX_SHAPES", 0)
        res = ResourceSet().create_resource(URI(str(path)))
        res.append(root)
        try:
            return writer.fast_xmi_bytes(res)
        finally:
            res.remove(root)


def pyecore_bytes(ms, root, path, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(writer, "FAST_XMI", False)
        ms.save(root, path)
    return path.read_bytes()


def coordinates_mission(ws):
    """Drones whose homes have their coordinates set in every order and subset, some emptied again."""
    mk = ws.models.create
    model = mk("mml", "DroneModel", name="q", maxSideLength=0.5, cruiseSpeed=8, climbRate=3, endurance=600,
               capabilities=["TakePhoto"])
    homes = [mk("mml", "Coordinate", longitude=1.5, latitude=2), mk("mml", "Coordinate", latitude=2, longitude=1.5),
             mk("mml", "Coordinate", latitude=-0.0), mk("mml", "Coordinate"),
             mk("mml", "Coordinate", altitude=3, longitude=1e-9, latitude=4),
             mk("mml", "Coordinate", latitude=4, altitude=3, longitude=1e300)]
    drones = []
    for i, home in enumerate(homes):
        features = {"name": f"d{i} <&\"'>", "model": model, "home": home}
        if i % 2:
            features = dict(reversed(list(features.items())))  # the same features set in the other order
        drones.append(mk("mml", "Drone", **features))
    drones[2].model = None  # a reference set back to None is unset, not written
    return mk("mml", "Mission", name="m", swarm=mk("mml", "Swarm", models=[model], drones=drones))


def test_specialised_and_generic_writers_write_the_same_bytes_in_any_feature_order(tmp_path, monkeypatch):
    ws = Workspace()
    shapes = {tuple(f.name for f in o._isset) for o in coordinates_mission(ws).eAllContents()}
    assert ("longitude", "latitude") in shapes and ("latitude", "longitude") in shapes
    generic = fast_bytes(coordinates_mission(ws), tmp_path / "g.xmi", monkeypatch, generic=True)
    special = fast_bytes(coordinates_mission(ws), tmp_path / "s.xmi", monkeypatch, generic=False)
    slow = pyecore_bytes(ws.models, coordinates_mission(ws), tmp_path / "p.xmi", monkeypatch)
    assert generic is not None and special == generic == slow
    assert b"<home latitude=\"2.0\" longitude=\"1.5\"/>" in special and b"<home latitude=\"-0.0\"/>" in special


def test_specialised_and_generic_writers_agree_on_every_output_model(tmp_path, monkeypatch):
    ws = Workspace()
    mission = ws.load_mission(ROOT / "examples" / "search_then_sweep" / "mission.xmi")
    models = build_models(ws, mission)
    trace = models.context.trace.to_model(ws.models, "mml2qbl", mission, models.qbl)
    # the trace first, while the models its hrefs name are in resources (fast_bytes takes each root out of one)
    ws.models.place(mission, tmp_path / "mission.xmi")
    ws.models.place(models.qbl, tmp_path / "mission.qbl.xmi")
    for name, root in {"trace": trace, "qbl": models.qbl, "divide": models.divide, "appr": models.appr,
                       "cover": models.cover, "mission": mission}.items():
        special = fast_bytes(root, tmp_path / f"{name}.xmi", monkeypatch, generic=False)
        generic = fast_bytes(root, tmp_path / f"{name}.xmi", monkeypatch, generic=True)
        assert special is not None and special == generic, name


def test_an_emptied_feature_is_unset_by_the_specialised_writer_as_by_the_generic_one(tmp_path, monkeypatch):
    ws = Workspace()
    sets = []
    for generic in (True, False):
        mission = coordinates_mission(ws)
        mission.swarm.models[0].capabilities.clear()  # an emptied list
        drone = mission.swarm.drones[0]
        drone.home = None  # a containment set back to None
        data = fast_bytes(mission, tmp_path / "e.xmi", monkeypatch, generic=generic)
        sets.append(([f.name for f in drone._isset], [f.name for f in mission.swarm.models[0]._isset], data))
    assert sets[0] == sets[1]
    assert "home" not in sets[1][0] and "capabilities" not in sets[1][1]
    assert b"capabilities" not in sets[1][2]


HOSTILE = '");__import__("flyaq").HOSTILE_RAN = 1;("'


def hostile_model():
    """A dynamic metamodel whose feature and class names would run code if they were ever compiled."""
    pkg = EPackage("hostile", nsURI="http://example.org/hostile", nsPrefix="h")
    child = EClass("C" + HOSTILE)
    child.eStructuralFeatures.append(EAttribute("v" + HOSTILE, EInt))
    top = EClass("Top")
    top.eStructuralFeatures.append(EAttribute("a" + HOSTILE, EString))
    top.eStructuralFeatures.append(EReference("k" + HOSTILE, child, containment=True, upper=-1))
    top.eStructuralFeatures.append(EReference("r" + HOSTILE, child))
    pkg.eClassifiers.extend([child, top])
    root = top()
    kids = [child() for _ in range(3)]
    setattr(kids[0], "v" + HOSTILE, 7)
    getattr(root, "k" + HOSTILE).extend(kids)
    setattr(root, "r" + HOSTILE, kids[1])
    setattr(root, "a" + HOSTILE, "text")
    return root


def test_no_metamodel_name_is_ever_compiled(tmp_path, monkeypatch):
    monkeypatch.setattr(writersteps, "_WRITERS", {})
    special = fast_bytes(hostile_model(), tmp_path / "h.xmi", monkeypatch, generic=False)
    generic = fast_bytes(hostile_model(), tmp_path / "h.xmi", monkeypatch, generic=True)
    assert not hasattr(flyaq, "HOSTILE_RAN")
    assert special is not None and special == generic
    assert writersteps._WRITERS  # the specialised path was taken
    for signature in writersteps._WRITERS:
        source = writersteps.writer_source(signature)
        assert "HOSTILE" not in source and "hostile" not in source
        assert set(signature) <= set(writersteps.STEPS)  # signatures only hold the fixed vocabulary


def test_the_writer_caches_are_bounded(tmp_path, monkeypatch):
    ws = Workspace()
    expected = fast_bytes(coordinates_mission(ws), tmp_path / "b.xmi", monkeypatch, generic=True)
    # compiled builders: a full cache sends the elements of a new signature to the generic loop
    monkeypatch.setattr(writersteps, "_WRITERS", {})
    monkeypatch.setattr(writersteps, "_MAX_WRITERS", 2)
    assert fast_bytes(coordinates_mission(ws), tmp_path / "b.xmi", monkeypatch, generic=False) == expected
    assert len(writersteps._WRITERS) == 2
    # writers of one save: beyond _MAX_SHAPES shapes, the generic loop
    monkeypatch.setattr(writersteps, "_MAX_WRITERS", 1024)
    made = []
    real = writersteps.writer_builder
    monkeypatch.setattr(writersteps, "writer_builder", lambda sig: made.append(sig) or real(sig))
    monkeypatch.setattr(writer, "_MAX_SHAPES", 3)
    assert fast_bytes(coordinates_mission(ws), tmp_path / "b.xmi", monkeypatch, generic=False) == expected
    assert len(made) == 3


@pytest.mark.parametrize("signature", [(), ("skip",), tuple(writersteps.STEPS)])
def test_every_step_compiles(signature):
    compile(writersteps.writer_source(signature), "<test>", "exec")
