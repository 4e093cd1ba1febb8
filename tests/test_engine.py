"""The transformation engine's ATL semantics, on the MML and QBL metamodels."""

from pathlib import Path

import pytest

from flyaq.engine import Transformation, TransformationError


def _mission(ws, n_drones=2):
    mk = ws.models.create
    model = mk("mml", "DroneModel", name="m")
    drones = [mk("mml", "Drone", name=f"d{i}", model=model,
                 home=mk("mml", "Coordinate", longitude=13.0, latitude=42.0 + i * 1e-3)) for i in range(n_drones)]
    mission = mk("mml", "Mission", name="x", swarm=mk("mml", "Swarm", models=[model], drones=drones))
    mission.graph = mk("mml", "TaskDependencyGraph")
    return mission


def test_matched_rules_create_then_bind_so_forward_references_resolve(ws):
    t = Transformation("t", "qbl")
    seen_at_bind = []

    @t.matched_rule("Mission", to={"m": "BehaviourModel"})
    def Mission2Model(ctx, s, m):
        # the drones come after the mission in containment order, yet their targets exist already
        m.drones.extend(ctx.resolve(d) for d in s.swarm.drones)
        seen_at_bind.extend(m.drones)

    @t.matched_rule("Drone", to={"d": "Drone"})
    def Drone2Drone(ctx, s, d):
        d.name = s.name

    mission = _mission(ws)
    ctx = t.run(ws.models, [mission])
    out = ctx.resolve(mission)
    assert [d.name for d in out.drones] == ["d0", "d1"]
    assert all(d.eClass.name == "Drone" and d.eClass.ePackage.name == "qbl" for d in seen_at_bind)
    assert [link.rule for link in ctx.trace.links] == ["Mission2Model", "Drone2Drone", "Drone2Drone"]


def test_most_specific_rule_wins_for_subclasses(ws):
    t = Transformation("t", "qbl")

    @t.matched_rule("TaskNode", to={"st": "State"})
    def Generic(ctx, s, st):
        st.name = "generic"

    @t.matched_rule("PhotoGridTask", to={"st": "State"})
    def Specific(ctx, s, st):
        st.name = "specific"

    mk = ws.models.create
    mission = _mission(ws)
    pgt = ws.models.package("monitoring").getEClassifier("PhotoGridTask")(name="p")
    mission.graph.tasks.extend([mk("mml", "InitialTask", name="i"), pgt])
    ctx = t.run(ws.models, [mission])
    assert ctx.resolve(pgt).name == "specific"
    assert ctx.resolve(mission.graph.tasks[0]).name == "generic"


def test_guard_excludes_elements(ws):
    t = Transformation("t", "qbl")

    @t.matched_rule("Drone", to={"d": "Drone"}, guard=lambda ctx, s: s.name != "d1")
    def D(ctx, s, d):
        d.name = s.name

    mission = _mission(ws)
    ctx = t.run(ws.models, [mission])
    assert [link.sources[0].name for link in ctx.trace.links] == ["d0"]
    assert ctx.resolve(mission.swarm.drones[1]) is mission.swarm.drones[1]


def test_unique_lazy_rule_makes_one_target_per_source_tuple_and_lazy_a_new_one_each_call(ws):
    t = Transformation("t", "qbl")

    @t.unique_lazy_rule(to={"m": "GroundMessage"})
    def Msg(ctx, task_name, text, m):
        m.name = f"{task_name}:{text}"

    @t.lazy_rule(to={"s": "State"})
    def NewState(ctx, label, s):
        s.name = label

    ctx = t.run(ws.models, [])
    a, b, c = ctx.call("Msg", "T", "m"), ctx.call("Msg", "T", "m"), ctx.call("Msg", "T", "m2")
    assert a is b and a is not c and a.name == "T:m"
    assert ctx.call("NewState", "x") is not ctx.call("NewState", "x")


def test_called_rule_gets_parameters_and_targets(ws):
    t = Transformation("t", "qbl")

    @t.called_rule(to={"op": "TakeOff"})
    def TakeOffTo(ctx, altitude, op):
        op.altitude = altitude

    ctx = t.run(ws.models, [])
    op = ctx.call("TakeOffTo", 25.0)
    assert op.eClass.name == "TakeOff" and op.altitude == 25.0


def test_resolve_temp_finds_named_target_patterns(ws):
    t = Transformation("t", "qbl")

    @t.matched_rule("Drone", to={"d": "Drone", "dbs": "DroneBehaviourSpecification"})
    def DroneTasks(ctx, s, d, dbs):
        dbs.drone = d

    mission = _mission(ws, 1)
    ctx = t.run(ws.models, [mission])
    drone = mission.swarm.drones[0]
    assert ctx.resolve_temp(drone, "dbs").drone is ctx.resolve(drone)
    with pytest.raises(TransformationError, match="resolveTemp"):
        ctx.resolve_temp(drone, "nope")


def test_errors_name_the_rule_and_element(ws):
    t = Transformation("t", "qbl")

    @t.matched_rule("Drone", to={"d": "Drone"})
    def Broken(ctx, s, d):
        raise ValueError("boom")

    with pytest.raises(TransformationError, match=r"rule Broken on Drone 'd0': boom"):
        t.run(ws.models, [_mission(ws)])


def test_cached_helper_runs_once_per_argument(ws):
    t = Transformation("t", "qbl")
    calls = []

    @t.helper(cached=True)
    def square(ctx, x):
        calls.append(x)
        return x * x

    ctx = t.run(ws.models, [])
    assert ctx.square(3) == 9 and ctx.square(3) == 9 and ctx.square(4) == 16
    assert calls == [3, 4]


def test_trace_saves_as_a_model(ws, tmp_path):
    t = Transformation("t", "qbl")

    @t.matched_rule("Mission", to={"m": "BehaviourModel"})
    def M(ctx, s, m):
        m.mission = s.name

    mission = _mission(ws)
    ctx = t.run(ws.models, [mission])
    out = ctx.resolve(mission)
    trace = ctx.trace.to_model(ws.models, "t", mission, out)
    ws.models.save(mission, tmp_path / "mission.xmi")
    ws.models.save(out, tmp_path / "out.xmi")
    ws.models.save(trace, tmp_path / "trace.xmi")
    assert b'<sources href="mission.xmi#/" xsi:type="mml:Mission"/>' in (tmp_path / "trace.xmi").read_bytes()
    from flyaq.workspace import Workspace

    back = Workspace().load(tmp_path / "trace.xmi")  # the hrefs resolve to the elements of the saved models
    assert back.links[0].rule == "M"
    assert back.links[0].sources[0].name == "x" and back.links[0].targets[0].mission == "x"
    assert Path(back.links[0].targets[0].eResource.uri.plain) == tmp_path / "out.xmi"
