"""flyaq.fresh: elements built on the direct path are the elements pyecore's own setters build."""

import pytest
from pyecore.ecore import BadValueError

from flyaq.resources import ModelSet


@pytest.fixture(scope="module")
def ms():
    return ModelSet()


def _slow(ms, package, cls, **features):
    obj = ms.eclass(package, cls)()
    for k, v in features.items():
        if isinstance(v, list):
            getattr(obj, k).extend(v)
        else:
            setattr(obj, k, v)
    return obj


def _build(ms, make):
    """A small QBL model with every kind of feature: attributes (real, int, string, bool, enum, many reals),
    single and many containments, and plain references."""
    phase = ms.qbl.getEClassifier("Phase").getEEnumLiteral("task")
    instant = ms.qbl.getEClassifier("ActionPhase").getEEnumLiteral("instant")
    drone = make("qbl", "Drone", name="d1", home=make("qbl", "Coordinate", longitude=13.0, latitude=42.0,
                                                       altitude=0.0))
    s0 = make("qbl", "State", name="s0", task="T", phase=phase)
    s1 = make("qbl", "State", name="s1", task="", phase=phase)
    cmd = make("qbl", "MavCommand", label="photo", command=203, params=[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    action = make("qbl", "Action", name="TakePhoto", phase=instant, commands=[cmd])
    goto = make("qbl", "GoTo", position=make("qbl", "Coordinate", longitude=13.1, latitude=42.1, altitude=20.0),
                heading=90.0)
    guards = [make("qbl", "True"), make("qbl", "Not", operand=make("qbl", "Found", target="x"))]
    t = make("qbl", "Transition", source=s0, target=s1, operation=goto, fluid=True, action=action,
             operationGuard=guards[0], actionGuard=guards[1])
    dbs = make("qbl", "DroneBehaviourSpecification", drone=drone, states=[s0, s1], transitions=[t],
               initialState=s0, finalState=s1, actions=[action], guards=guards)
    return make("qbl", "BehaviourModel", mission="m", drones=[drone], behaviours=[dbs]), (s0, cmd, goto, t)


def _slots(obj):
    return sorted(k for k in obj.__dict__ if not k.startswith("_") and k not in ("listeners", "dyn_inst"))


def test_fresh_and_pyecore_paths_give_the_same_elements(ms, tmp_path):
    fast, (fs0, fcmd, fgoto, ft) = _build(ms, ms.create)
    slow, (ss0, scmd, sgoto, st) = _build(ms, lambda p, c, **f: _slow(ms, p, c, **f))
    for a, b in ((fs0, ss0), (fcmd, scmd), (fgoto, sgoto), (ft, st)):
        assert _slots(a) == _slots(b)
        assert sorted(f.name for f in a._isset) == sorted(f.name for f in b._isset)
        assert (a.eContainer().eClass.name, a.eContainmentFeature().name) == \
            (b.eContainer().eClass.name, b.eContainmentFeature().name)
        assert sorted(f.name for _, f in a._inverse_rels) == sorted(f.name for _, f in b._inverse_rels)
    assert list(fcmd.params) == list(scmd.params) and type(fcmd.params) is type(scmd.params)
    assert fgoto.position.eContainer() is fgoto and ft.operation is fgoto
    ms.save(fast, tmp_path / "fast.xmi")
    ms.save(slow, tmp_path / "slow.xmi")
    assert (tmp_path / "fast.xmi").read_bytes() == (tmp_path / "slow.xmi").read_bytes()


def test_a_value_of_the_wrong_type_is_refused_by_pyecore(ms):
    with pytest.raises(BadValueError):
        ms.create("qbl", "State", name=3)
    with pytest.raises(BadValueError):
        ms.create("qbl", "Transition", operation=ms.create("qbl", "State", name="s"))
    with pytest.raises(BadValueError):
        ms.create("qbl", "MavCommand", params=["x"])


def test_integers_are_reals_where_the_feature_is_real(ms):
    c = ms.create("qbl", "Coordinate", longitude=13, latitude=42, altitude=10)
    assert (c.longitude, c.latitude, c.altitude) == (13.0, 42.0, 10.0)
    assert all(type(v) is float for v in (c.longitude, c.latitude, c.altitude))


def test_a_contained_value_moves_to_its_new_container_as_in_pyecore(ms):
    pos = ms.create("qbl", "Coordinate", longitude=1.0, latitude=2.0, altitude=3.0)
    g1 = ms.create("qbl", "GoTo", position=pos)
    g2 = ms.create("qbl", "GoTo", position=pos)
    assert pos.eContainer() is g2 and g1.position is None


def test_extend_appends_in_order_and_keeps_a_set_unique(ms):
    dbs = ms.create("qbl", "DroneBehaviourSpecification")
    states = [ms.create("qbl", "State", name=f"s{k}") for k in range(5)]
    ms.extend(dbs, "states", states[:3])
    ms.extend(dbs, "states", states[3:])
    assert [s.name for s in dbs.states] == ["s0", "s1", "s2", "s3", "s4"]
    assert all(s.eContainer() is dbs for s in states)
    hover = ms.create("qbl", "Hover")
    done = ms.create("qbl", "Done", name="m", task="T")
    ms.extend(hover, "messages", [done, done])
    assert list(hover.messages) == [done]
    # later pyecore operations on the same collections still work
    dbs.states.remove(states[0])
    assert [s.name for s in dbs.states] == ["s1", "s2", "s3", "s4"] and states[0].eContainer() is None


def test_new_element_has_the_state_pyecore_gives_an_instance(ms):
    from flyaq.fresh import new_element

    for cls in ("State", "Transition", "GoTo", "Coordinate", "BehaviourModel"):
        eclass = ms.eclass("qbl", cls)
        a, b = new_element(eclass), eclass()
        assert type(a) is type(b) and a.eClass is b.eClass
        assert {k: type(v) for k, v in a.__dict__.items()} == {k: type(v) for k, v in b.__dict__.items()}
        assert a.dyn_inst is a and a in set(eclass.allInstances())
    with pytest.raises(TypeError):
        new_element(ms.eclass("qbl", "Operation"))  # abstract


def test_paused_gc_keep_freezes_what_was_made_and_resumes_collection():
    import gc

    from flyaq.fresh import paused_gc

    assert gc.isenabled()
    before = gc.get_freeze_count()
    try:
        with paused_gc():
            junk = [[i] for i in range(1000)]
            assert not gc.isenabled()
        assert gc.isenabled() and gc.get_freeze_count() == before  # a library call leaves nothing frozen
        with paused_gc(keep=True):
            junk = [[i] for i in range(1000)]
        # a command line run: what it made is frozen (no collection walks it again), collection goes on
        assert gc.isenabled() and gc.get_freeze_count() >= before + 1000
        del junk
    finally:
        gc.unfreeze()
