"""flyaq.models.elements and makers (flyaq.fresh): elements built on the direct path are the elements pyecore's own
setters build."""

import pytest
from pyecore.ecore import BadValueError

from flyaq.models import ModelSet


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
    from flyaq.models.elements import new_element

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

    from flyaq.models.gcpause import paused_gc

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


# -- the specialised makers (create_fresh) against the one-loop reference (create_generic) and pyecore ------------

def _describe(obj):
    """What pyecore can see of an element made a moment ago: its slots in order (holder class, feature, flags,
    value), its set features in order, its container, and the inverse relations its values record."""
    def show(v):
        return (v.eClass.name, getattr(v, "name", None)) if hasattr(v, "eClass") else v

    slots = []
    for key, holder in obj.__dict__.items():
        if key.startswith("_") or key in ("listeners", "dyn_inst"):
            slots.append((key, type(holder).__name__))
        elif hasattr(holder, "_value"):
            slots.append((key, type(holder).__name__, holder.feature.name, holder.is_ref, holder.is_cont,
                          show(holder._value)))
        else:
            slots.append((key, type(holder).__name__, [show(v) for v in holder]))
    refs = sorted((k, sorted(f.name for o, f in v._inverse_rels if o is obj))
                  for k, v in ((k, getattr(obj, k)) for k in obj.__dict__ if not k.startswith("_"))
                  if hasattr(v, "_inverse_rels"))
    cont = obj.eContainer()
    return (slots, [f.name for f in obj._isset], refs, cont and cont.eClass.name,
            obj.eContainmentFeature() and obj.eContainmentFeature().name)


def _transition_features(ms, order):
    phase = ms.qbl.getEClassifier("Phase").getEEnumLiteral("task")
    values = {"source": ms.create("qbl", "State", name="a", phase=phase),
              "target": ms.create("qbl", "State", name="b", task="T"),
              "operation": ms.create("qbl", "GoTo", heading=90, position=ms.create(
                  "qbl", "Coordinate", altitude=3, latitude=2.0, longitude=1.0)),
              "fluid": True,
              "action": ms.create("qbl", "Action", name="TakePhoto")}
    return {k: values[k] for k in order}


@pytest.mark.parametrize("order", [("source", "target", "operation", "fluid", "action"),
                                   ("action", "fluid", "operation", "target", "source"),
                                   ("operation", "source"), ("fluid",), ()])
def test_a_maker_gives_what_the_generic_loop_and_pyecore_give_for_any_order_of_names(ms, order):
    from flyaq.models.makers import create_fresh, create_generic

    eclass = ms.eclass("qbl", "Transition")
    made = [create_fresh(eclass, _transition_features(ms, order)) for _ in range(2)]  # the second: a cached maker
    generic = create_generic(eclass, _transition_features(ms, order))
    slow = _slow(ms, "qbl", "Transition", **_transition_features(ms, order))
    assert _describe(made[0]) == _describe(made[1]) == _describe(generic)
    assert _slots(made[0]) == _slots(slow)
    assert sorted(f.name for f in made[0]._isset) == sorted(f.name for f in slow._isset)
    if "operation" in order:
        goto = made[1].operation
        assert goto.eContainer() is made[1] and goto.eContainmentFeature().name == "operation"
        assert _describe(goto) == _describe(generic.operation)
        assert type(goto.position.altitude) is float and goto.heading == 90.0


def test_a_cached_maker_still_refuses_a_wrong_value_with_pyecores_error(ms):
    from flyaq.models.makers import create_generic

    ms.create("qbl", "Coordinate", longitude=1.0, latitude=2.0, altitude=3.0)  # the maker exists now
    for make in (ms.create, lambda p, c, **f: create_generic(ms.eclass(p, c), f)):
        with pytest.raises(BadValueError):
            make("qbl", "Coordinate", longitude=1.0, latitude="2", altitude=3.0)
        with pytest.raises(BadValueError):
            make("qbl", "GoTo", position=ms.create("qbl", "State"), heading=1.0)
        with pytest.raises(BadValueError):
            make("qbl", "MavCommand", label="x", command=1, params=[0.0, "y"])
        with pytest.raises(TypeError):
            make("qbl", "Operation")  # abstract


def test_a_cached_maker_moves_an_already_contained_value_as_pyecore_does(ms):
    pos = ms.create("qbl", "Coordinate", longitude=1.0, latitude=2.0, altitude=3.0)
    first = [ms.create("qbl", "GoTo", position=pos, heading=1.0) for _ in range(2)]
    assert pos.eContainer() is first[1] and first[0].position is None
    assert type(first[1].__dict__["position"]).__name__ == "EValue"  # pyecore's setter did it


def test_a_hostile_feature_name_is_never_compiled(ms):
    import builtins

    from flyaq.models.makers import create_fresh, create_generic, maker_source

    eclass = ms.eclass("qbl", "State")
    hostile = '"); __import__("builtins").flyaq_pwned = True  # \n    import os; os._exit(3)\n'
    names = ("name", hostile, "obj", "k0", "E", "features")  # unknown names, some like the maker's own
    source, namespace = maker_source(eclass, names)
    assert hostile not in source and "pwned" not in source and "features.values()" in source
    values = {"name": "s", hostile: 1, "obj": 2, "k0": 3, "E": 4, "features": 5}
    made, generic = create_fresh(eclass, dict(values)), create_generic(eclass, dict(values))
    assert not hasattr(builtins, "flyaq_pwned")
    assert list(made.__dict__) == list(generic.__dict__)  # the unknown names are plain attributes, as in pyecore
    assert (made.name, getattr(made, hostile), made.obj, made.k0, made.E, made.features) == ("s", 1, 2, 3, 4, 5)


def test_a_full_maker_cache_falls_back_to_the_generic_loop(ms, monkeypatch):
    from flyaq.models import makers as fresh

    monkeypatch.setattr(fresh, "_MAX_MAKERS", 0)
    eclass = ms.eclass("qbl", "Coordinate")
    made = fresh.create_fresh(eclass, {"altitude": 1, "longitude": 2.0})  # a new order: no maker is made
    assert ("altitude", "longitude") not in fresh._MAKERS.get(id(eclass), {})
    assert _describe(made) == _describe(fresh.create_generic(eclass, {"altitude": 1, "longitude": 2.0}))


def test_new_element_registers_as_weakset_add_does():
    import gc

    from pyecore.ecore import EObject

    from flyaq.models.elements import new_element

    ms = ModelSet()
    eclass = ms.eclass("qbl", "State")
    instances = EObject._instances
    keep = new_element(eclass)
    doomed = new_element(eclass)
    it = iter(instances)
    next(it)  # while an iteration is open, a dead element waits in the pending removals
    del doomed
    gc.collect()
    assert instances._pending_removals
    made = new_element(eclass)
    assert not instances._pending_removals  # committed first, as WeakSet.add does
    it.close()
    assert keep in instances and made in instances and made in set(eclass.allInstances())


def test_extend_of_references_refuses_a_wrong_class_and_moves_a_contained_value_as_pyecore(ms):
    dbs = ms.create("qbl", "DroneBehaviourSpecification")
    with pytest.raises(BadValueError):
        ms.extend(dbs, "states", [ms.create("qbl", "State", name="a"), ms.create("qbl", "GoTo")])
    assert [x.name for x in dbs.states] == ["a"]  # pyecore appended what it took before refusing
    dbs, other = ms.create("qbl", "DroneBehaviourSpecification"), ms.create("qbl", "DroneBehaviourSpecification")
    s = ms.create("qbl", "State", name="s")
    ms.extend(other, "states", [s])
    ms.extend(dbs, "states", [s])  # already contained: pyecore's extend moves it
    assert s.eContainer() is dbs and list(other.states) == [] and list(dbs.states) == [s]


def test_extend_checks_every_value_of_a_list_of_mixed_classes(ms):
    def guards():
        return [ms.create("qbl", "True"), ms.create("qbl", "Not", operand=ms.create("qbl", "True")),
                ms.create("qbl", "True")]

    dbs = ms.create("qbl", "DroneBehaviourSpecification")
    ms.extend(dbs, "guards", guards())
    assert [g.eClass.name for g in dbs.guards] == ["True", "Not", "True"]
    slow = _slow(ms, "qbl", "DroneBehaviourSpecification", guards=guards())
    assert type(dbs.__dict__["guards"]) is type(slow.__dict__["guards"])
    for wrong in (ms.create("qbl", "State"), 3):
        with pytest.raises(BadValueError):
            ms.extend(ms.create("qbl", "DroneBehaviourSpecification"), "guards", [*guards(), wrong])
