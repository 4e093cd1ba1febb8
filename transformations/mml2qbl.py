"""MML2QBL: the paper's rules (section 3.3, Listing 1) from a mission to one drone behaviour specification per drone.

Read it beside the paper. Inputs, as in Listing 1's ``create OUT : QBL from IN : MML, IN_APPR : APPR,
IN_COVER : COVER, IN_DIVIDE : DIVIDE``: the mission, and the Divide, Appr and Cover models that
:mod:`flyaq.planning` recorded. Every rule is named after the paper's concept:

* ``Mission2BehaviourModel`` and ``DroneTasks`` (matched rules);
* ``MissionEntering`` / ``MissionEntering_WAIT`` / ``MissionEntering_TAKEOFF`` (ME rule; the wait on the ground
  is flyaq's addition: a drone whose first task waits for messages waits for them before it takes off, and
  ``GroundWait`` does the same, landed at home, before a later task),
  ``MissionTasks`` / ``MissionTask`` (MTE rule),
  ``MissionLeaving`` / ``MissionLeaving_LAND`` (ML rule) (called rules);
* ``Approach`` (the notation s -p-> v: fluid GoTos, the last one non-fluid), ``CoverPoint`` (s -p,a,tg-> s'),
  ``NotifyTrack`` and ``NotifyDone`` (called rules);
* ``Done`` (done_j^i) and ``GroundMessage`` (track's m and m') (unique lazy rules: one message per source tuple).

Positions cp of the drones are tracked while transitions are made, and every Appr / Cover / Divide lookup checks
that the recorded call started where the drone is (``same_coordinates``), as the helpers of Listing 1 do.
"""

from __future__ import annotations

from flyaq.camera import in_flight
from flyaq.ecoreutil import is_a
from flyaq.engine import Transformation
from flyaq.extensions import Search, Track
from flyaq.flight import params_of
from flyaq.models.elements import value_of
from flyaq.workspace import is_null_action

__all__ = ["mml2qbl", "TOLERANCE_DEG"]

mml2qbl = Transformation("mml2qbl", target_package="qbl")

TOLERANCE_DEG = 1e-7  # ~1 cm: recorded coordinates are compared with this tolerance



# ---------------------------------------------------------------------------------------------------------------
# Helpers (Listing 1, lines 4-12): look the auxiliary functions' results up in the Divide, Appr and Cover models.
# ---------------------------------------------------------------------------------------------------------------
def same_coordinates(a, b) -> bool:
    return (abs(a.longitude - b[0]) <= TOLERANCE_DEG and abs(a.latitude - b[1]) <= TOLERANCE_DEG
            and abs((a.altitude or 0.0) - b[2]) <= 1e-3)


def _records(ctx, model, key):
    """The mappings of input model ``model`` ('divide', 'appr', 'cover') grouped by ``key(input)``, in model order;
    built once per run, so a look-up no longer scans every mapping."""
    index = ctx._helper_cache.get(("#records", model))
    if index is None:
        index = {}
        for m in ctx.inputs[model].mappings:
            index.setdefault(key(m.input), []).append(m)
        ctx._helper_cache[("#records", model)] = index
    return index


def _literal(ctx, class_name, feature, name):
    """The literal ``name`` of the enumeration typing ``class_name``'s ``feature`` (looked up once)."""
    key = ("#literal", class_name, feature, name)
    lit = ctx._helper_cache.get(key)
    if lit is None:
        eclass = ctx.models.eclass(ctx.transformation.target_package, class_name)
        lit = ctx._helper_cache[key] = eclass.findEStructuralFeature(feature).eType.getEEnumLiteral(name)
    return lit


@mml2qbl.helper
def divide(ctx, task, drone):
    """The sub-zone Divide assigned to ``drone`` in ``task``."""
    for m in _records(ctx, "divide", lambda i: i.task).get(task.name, ()):
        if m.input.task == task.name:
            for part in m.output.parts:
                if part.drone == drone.name:
                    return part
    raise LookupError(f"no Divide record for task '{task.name}' and drone '{drone.name}'")


@mml2qbl.helper
def appr(ctx, drone, task_name, start):
    """The approach path of ``drone`` towards ``task_name`` ('' = home) starting at ``start`` (lon, lat, alt)."""
    for m in _records(ctx, "appr", lambda i: (i.drone, i.task)).get((drone.name, task_name), ()):
        if m.input.drone == drone.name and m.input.task == task_name and same_coordinates(m.input.start, start):
            return [(c.longitude, c.latitude, c.altitude) for c in m.output.path]
    raise LookupError(f"no Appr record for drone '{drone.name}' towards '{task_name or 'home'}' from {start}")


@mml2qbl.helper
def cover(ctx, drone, task, start):
    """The enriched points (lon, lat, alt, heading) of ``drone`` in ``task``, the visit starting at ``start``."""
    for m in _records(ctx, "cover", lambda i: (i.drone, i.task)).get((drone.name, task.name), ()):
        if m.input.drone == drone.name and m.input.task == task.name and same_coordinates(m.input.start, start):
            # thousands of points per drone: their five features read directly (value_of), not one descriptor each
            return [(value_of(p, "longitude"), value_of(p, "latitude"), value_of(p, "altitude"),
                     value_of(p, "heading"), value_of(p, "pointOfInterest")) for p in m.output.points]
    raise LookupError(f"no Cover record for drone '{drone.name}' in task '{task.name}' from {start}")


@mml2qbl.helper
def S(ctx, drone):
    """S(d): the tasks of ``drone``, ordered by the dependency graph (breadth-first)."""
    return [t for t in ctx.inputs["graph"].order if is_a(t, "Task") and drone in t.drones]


@mml2qbl.helper
def prec(ctx, task):
    """prec(t): the tasks immediately preceding ``task``."""
    return ctx.inputs["graph"].prec[id(task)]


@mml2qbl.helper
def succ(ctx, task):
    return ctx.inputs["graph"].succ[id(task)]


@mml2qbl.helper
def drones_of(ctx, task):
    """S(t): the drones involved in ``task`` (none for the initial and final tasks)."""
    return list(task.drones) if is_a(task, "Task") else []


@mml2qbl.helper
def enabler(ctx, task):
    """enabler(t_h) = {done_j^k | t_k in prec(t_h), d_j in S(t_k)}."""
    return [ctx.call("Done", tk, dj) for tk in ctx.prec(task) for dj in ctx.drones_of(tk)]


@mml2qbl.helper(cached=True)
def spec(ctx, task):
    """The task in generic concepts (zone, strategy, action), through its extension's mapping."""
    return ctx.inputs["workspace"].task_spec(task)


# ---------------------------------------------------------------------------------------------------------------
# Building blocks of a drone behaviour specification.
# ---------------------------------------------------------------------------------------------------------------
class DBSBuilder:
    """States and transitions of one DBS; ``cp`` is the drone's current position (lon, lat, alt).

    Elements are made with all their features at once (``ctx.create(..., feature=value)``), which takes the direct
    path for new elements, and join the DBS together at the end (:meth:`close`)."""

    def __init__(self, ctx, dbs, home):
        self.ctx, self.dbs = ctx, dbs
        self.count = 0
        self.cp = home
        self.home = home
        self.approach_start = None
        self.states, self.transitions, self.guards = [], [], []
        self._not_found = {}  # search target -> the shared guard ¬found(target)
        self._task, self._task_name, self._phases = None, "", {}

    def state(self, task=None, phase="task", name=None):
        s = self.ctx.create("State", name=name or f"s{self.count}", task=self.task_name(task),
                            phase=self.phase(phase))
        if name is None:
            self.count += 1
        self.states.append(s)
        return s

    def task_name(self, task):
        # asked for every state: the task's name read from the mission once per task
        if task is None:
            return ""
        if task is not self._task:
            self._task, self._task_name = task, task.name
        return self._task_name

    def phase(self, name):
        lit = self._phases.get(name)
        if lit is None:
            lit = self._phases[name] = _literal(self.ctx, "State", "phase", name)
        return lit

    def label(self, state, task, phase):
        state.task = self.task_name(task)
        state.phase = self.phase(phase)

    def transition(self, source, op, target, *, action=None, fluid=False, guard=None):
        """(source, op, target, action, fluid, guard, guard); an unset guard is t (true)."""
        features = {"source": source, "target": target, "operation": op, "fluid": fluid}
        if action is not None:
            features["action"] = action
        if guard is not None:
            features["operationGuard"] = features["actionGuard"] = guard
        t = self.ctx.create("Transition", **features)
        self.transitions.append(t)
        return t

    def not_found(self, target_name):
        """¬found(tg), one formula per drone and target, shared by the transitions it guards."""
        guard = self._not_found.get(target_name)
        if guard is None:
            guard = self.ctx.create("Not", operand=self.ctx.create("Found", target=target_name))
            self._not_found[target_name] = guard
            self.guards.append(guard)
        return guard

    def coordinate(self, lon, lat, alt):
        return self.ctx.create("Coordinate", longitude=float(lon), latitude=float(lat), altitude=float(alt))

    def goto(self, point, heading=None):
        position = self.coordinate(*point[:3])
        if heading is None:
            op = self.ctx.create("GoTo", position=position)
        else:
            op = self.ctx.create("GoTo", position=position, heading=float(heading))
        self.cp = tuple(point[:3])
        return op

    def close(self):
        """Put the states, transitions and shared guards into the DBS, in the order they were made."""
        ms = self.ctx.models
        ms.extend(self.dbs, "states", self.states)
        ms.extend(self.dbs, "transitions", self.transitions)
        ms.extend(self.dbs, "guards", self.guards)


# ---------------------------------------------------------------------------------------------------------------
# Matched rules.
# ---------------------------------------------------------------------------------------------------------------
@mml2qbl.matched_rule("Mission", to={"m": "BehaviourModel"})
def Mission2BehaviourModel(ctx, s, m):
    m.mission = s.name
    m.drones.extend([ctx.resolve(d) for d in s.swarm.drones])
    m.behaviours.extend([ctx.resolve_temp(d, "dbs") for d in s.swarm.drones])
    ctx.inputs["messages_root"] = m


@mml2qbl.matched_rule("Drone", to={"d": "Drone", "dbs": "DroneBehaviourSpecification"})
def DroneTasks(ctx, s, d, dbs):
    # Listing 1, lines 14-24
    d.name = s.name
    d.home = ctx.create("Coordinate", longitude=s.home.longitude, latitude=s.home.latitude, altitude=0.0)
    dbs.drone = d
    b = DBSBuilder(ctx, dbs, (s.home.longitude, s.home.latitude, 0.0))
    dbs.initialState = b.state(phase="entering", name="s0")
    dbs.finalState = b.state(phase="leaving", name="sf")
    b.count = 1
    s1 = ctx.call("MissionEntering", s, b)
    last = ctx.call("MissionTasks", s, b, s1)
    ctx.call("MissionLeaving", s, b, last)
    b.close()


# ---------------------------------------------------------------------------------------------------------------
# ME rule: take off to the altitude of the first approach point.
# ---------------------------------------------------------------------------------------------------------------
@mml2qbl.called_rule()
def MissionEntering(ctx, drone, b):
    tasks = ctx.S(drone)
    if tasks:
        p = ctx.appr(drone, tasks[0].name, b.home)
    else:
        p = ctx.appr(drone, "", b.home)
    airborne = [pt for pt in p if pt[2] > 0.0]
    altitude = airborne[0][2] if airborne else 0.0
    start = b.dbs.initialState
    if tasks and altitude > 0.0:
        start = ctx.call("MissionEntering_WAIT", b, start, tasks[0])
    s1 = b.state(phase="entering")
    ctx.call("MissionEntering_TAKEOFF", b, start, s1, altitude)
    # the first approach was planned from the ground at home; its take-off column is what TakeOff flew
    b.approach_start = b.home
    return s1


@mml2qbl.called_rule()
def MissionEntering_WAIT(ctx, b, s0, task):
    """A first task that waits for enabler messages is waited for on the ground, disarmed (no energy spent):
    (s0, Hover(enabler(t_1)), s0', ⊥, f, t, t) before the TakeOff. The schedule (:mod:`.schedule`) sets the Hover's
    take-off time, when the messages are estimated to be one flight to the task's entry away; the entry Hover
    still waits for the messages. Returns the state the TakeOff starts from (``s0`` when nothing is waited for)."""
    messages = ctx.enabler(task)
    if not messages:
        return s0
    return _ground_wait(ctx, b, s0, messages, b.state(phase="entering", name="s0w"))


@mml2qbl.called_rule()
def GroundWait(ctx, drone, b, task, s, following):
    """Landed at home after ``task`` (a sortie break the planner chose because the next task's wait is long,
    :mod:`flyaq.planning.groundwaits`, or one for the battery): when the next task ``following`` waits for
    another drone's message, (s, Hover(enabler(following)), s', ⊥, f, t, t) after the battery swap, on the ground,
    disarmed; the schedule sets its take-off time as for the first task's wait. Returns the state the TakeOff
    starts from."""
    messages = ctx.enabler(following)
    if all(m.drone is not None and m.drone.name == drone.name for m in messages):
        return s  # nothing another drone sends: the next take-off follows the swap
    return _ground_wait(ctx, b, s, messages, b.state(task))


def _ground_wait(ctx, b, s, messages, waited):
    wait = ctx.create("Hover")
    wait.messages.extend(messages)
    b.transition(s, wait, waited, fluid=False)
    return waited


@mml2qbl.called_rule(to={"op": "TakeOff"})
def MissionEntering_TAKEOFF(ctx, b, s0, s1, altitude, op):
    op.altitude = float(altitude)
    b.transition(s0, op, s1, fluid=False)
    b.cp = (b.cp[0], b.cp[1], float(altitude))


# ---------------------------------------------------------------------------------------------------------------
# MTE rule: for every task S(d_i)_j, approach it, wait for its enablers, cover it, notify.
# ---------------------------------------------------------------------------------------------------------------
@mml2qbl.called_rule()
def MissionTasks(ctx, drone, b, s):
    for j, task in enumerate(ctx.S(drone), start=1):
        s = ctx.call("MissionTask", drone, b, task, s)
    return s


@mml2qbl.called_rule()
def MissionTask(ctx, drone, b, task, s_j):
    spec = ctx.spec(task)
    b.label(s_j, task, "entering")
    # s_j -q-> v_j, q = Appr(cp_i, l_i, C); the recorded path starts at the drone's position
    q = ctx.appr(drone, task.name, b.approach_start or b.cp)
    b.approach_start = None
    v = ctx.call("Approach", b, s_j, q, task, "entering")
    # (v_j, Hover(enabler(t_j)), v_j^1, ⊥, f, t, t)
    v1 = b.state(task)
    hover = ctx.create("Hover")
    hover.messages.extend(ctx.enabler(task))
    b.transition(v, hover, v1, fluid=False)
    if spec.heading is not None:
        # a task with a fixed heading turns once, before its first point of interest
        head = ctx.create("HeadTo")
        head.angle = int(round(spec.heading)) % 360
        nxt = b.state(task)
        b.transition(v1, head, nxt, fluid=False)
        v1 = nxt
    # v_j^k -p_k,a,tg-> v_j^{k+1} for every enriched point of Cover(cp_i, l_i, d); a task flown in several
    # sorties has one Cover record per sortie, with a sortie break between them (SortieBreak)
    first_cover_state = v1
    cur = v1
    action = None if is_null_action(spec.action) else spec.action
    pieces = _records(ctx, "cover", lambda i: (i.drone, i.task)).get((drone.name, task.name), ())
    for n in range(max(1, len(pieces))):
        points = ctx.cover(drone, task, b.cp)
        cur = ctx.call("CoverPoints", b, task, cur, points, action, spec)
        if n + 1 < len(pieces):
            cur = ctx.call("SortieBreak", drone, b, task, cur, pieces[n + 1])
    # NotifyTrack(v_j^1, m', v_j^{n+1}, m, r_j, t_j)
    r = ctx.call("NotifyTrack", b, task, spec, cur, first_cover_state)
    # (r_j, Notify(S(t'), done_j^i), s_{j+1}, ⊥, t, t, t)
    nxt = ctx.call("NotifyDone", drone, b, task, r)
    if pieces and pieces[-1].output.sortieEnds:
        # the next task does not fit this sortie: home, swap, and the next approach from home
        nxt = ctx.call("SortieBreak", drone, b, task, nxt, None)
    return nxt


@mml2qbl.called_rule()
def CoverPoints(ctx, b, task, cur, points, action, spec):
    """The cover points of one sortie; returns the state after the last. Photos taken in flight
    (:func:`flyaq.camera.in_flight`: the task's capture, a polygon or a line, an instantaneous action) are fluid
    GoTos carrying the photo: the drone passes them at the lane speed."""
    continuous = action is not None and _continuous(action)
    passed = action is not None and not continuous and in_flight(task, spec.zone, action)
    interesting = [k for k, p in enumerate(points) if p[4]]
    first, last = (interesting[0], interesting[-1]) if interesting else (None, None)
    for k, point in enumerate(points):
        # instantaneous actions at every point of interest; continuous ones from the first to the last
        if action is None or not point[4]:
            phase = None
        elif not continuous:
            phase = "instant"
        elif k == first:
            phase = "start"
        elif k == last:
            phase = "stop"
        else:
            phase = None
        nxt = b.state(task)
        ctx.call("CoverPoint", b, cur, point, action, phase, spec, nxt, passed)
        cur = nxt
    if continuous and first is not None and first == last:
        # one point of interest: the continuous action starts and stops there
        nxt = b.state(task)
        ctx.call("CoverPoint", b, cur, None, action, "stop", spec, nxt)
        cur = nxt
    return cur


@mml2qbl.called_rule()
def SortieBreak(ctx, drone, b, task, s, resume):
    """The end of a sortie at ``s``: GoTo along the Appr path home, Land, Hover(duration = batterySwapTime) on the
    ground while the battery is swapped, between two tasks the wait for the next one's messages (``GroundWait``),
    TakeOff, then (``resume``: the task's next Cover record) Appr from home to
    where the task resumes; without ``resume`` the next task's approach starts at home. Returns the last state."""
    p = ctx.appr(drone, "", b.cp)
    points = [pt for pt in p if pt[2] > 0.0 and not _near(pt, b.cp)]
    for pt in points:
        nxt = b.state(task)
        b.transition(s, b.goto(pt), nxt, fluid=False)
        s = nxt
    landed = b.state(task)
    b.transition(s, ctx.create("Land"), landed, fluid=False)
    b.cp = b.home
    swap = ctx.create("Hover", duration=float(params_of(drone).batterySwapTime))
    swapped = b.state(task)
    b.transition(landed, swap, swapped, fluid=False)
    if resume is None:
        following = ctx.S(drone)[ctx.S(drone).index(task) + 1]
        swapped = ctx.call("GroundWait", drone, b, task, swapped, following)
        q = ctx.appr(drone, following.name, b.home)
    else:
        start = resume.input.start
        q = _resume_path(ctx, drone, task, (start.longitude, start.latitude, start.altitude or 0.0))
    airborne = [pt for pt in q if pt[2] > 0.0]
    up = b.state(task)
    ctx.call("MissionEntering_TAKEOFF", b, swapped, up, airborne[0][2] if airborne else 0.0)
    if resume is None:
        b.approach_start = b.home
        return up
    return ctx.call("Approach", b, up, q, task, "task")


def _resume_path(ctx, drone, task, target):
    """The Appr record of ``drone`` towards ``task`` from home that ends at ``target`` (where a sortie resumes)."""
    home = (drone.home.longitude, drone.home.latitude, 0.0)
    for m in _records(ctx, "appr", lambda i: (i.drone, i.task)).get((drone.name, task.name), ()):
        path = m.output.path
        if same_coordinates(m.input.start, home) and path and same_coordinates(path[-1], target):
            return [(c.longitude, c.latitude, c.altitude) for c in path]
    raise LookupError(f"no Appr record for drone '{drone.name}' from home back to task '{task.name}'")


def _continuous(action):
    kind = action.kind
    return kind is not None and getattr(kind, "name", str(kind)) == "continuous"


@mml2qbl.called_rule()
def Approach(ctx, b, s, path, task, phase):
    """s -p-> v: GoTo every point of ``path`` after the current position; fluid except the last."""
    points = list(path)
    # drop the points already flown: the start, and the take-off column below the current position
    while points and _below(points[0], b.cp):
        points = points[1:]
    if not points:
        return s
    cur = s
    for k, p in enumerate(points):
        nxt = b.state(task, phase=phase)
        b.transition(cur, b.goto(p), nxt, fluid=k < len(points) - 1)
        cur = nxt
    return cur


def _below(p, q):
    """``p`` is on the vertical through ``q``, not above it."""
    return abs(p[0] - q[0]) <= TOLERANCE_DEG and abs(p[1] - q[1]) <= TOLERANCE_DEG and p[2] <= q[2] + 1e-3


def _near(p, q):
    return abs(p[0] - q[0]) <= TOLERANCE_DEG and abs(p[1] - q[1]) <= TOLERANCE_DEG and abs(p[2] - q[2]) <= 1e-3


@mml2qbl.called_rule()
def CoverPoint(ctx, b, s, point, action, phase, spec, s_next, passed=False):
    """(s, GoTo(c), s', a, a = ⊥ or ``passed``, ¬found(tg), ¬found(tg)) for the enriched point p = (c, α);
    ``passed``: a photo taken in flight, the GoTo fluid with its action."""
    if point is None:
        op = ctx.create("NoOp")
    else:
        op = b.goto(point, heading=point[3])
    qbl_action = ctx.call("Action2Action", b.dbs, action, phase) if phase is not None else None
    guard = b.not_found(_target_name(spec.strategy.target)) if isinstance(spec.strategy, Search) else None
    b.transition(s, op, s_next, action=qbl_action, fluid=qbl_action is None or (passed and point is not None),
                 guard=guard)


def _target_name(target):
    return (getattr(target, "name", "") or "") if target is not None else ""


@mml2qbl.unique_lazy_rule(to={"a": "Action"})
def Action2Action(ctx, dbs, action, phase, a):
    """An MML action in one phase, through its extension's translation into low-level commands: made once per
    drone, kept in its DBS's actions, referred to by every transition that performs it."""
    commands = []
    for cmd in ctx.inputs["workspace"].translate_action(action, phase):
        if hasattr(cmd, "command"):
            commands.append(ctx.create("MavCommand", label=cmd.label, command=int(cmd.command),
                                       params=[float(x) for x in cmd.params]))
        else:
            commands.append(ctx.create("Report", text=cmd.text))
    ctx.models.extend(a, "commands", commands)
    a.name = action.eClass.name
    a.phase = _literal(ctx, "Action", "phase", phase)
    ctx.models.extend(dbs, "actions", [a])


@mml2qbl.called_rule()
def NotifyTrack(ctx, b, task, spec, s, first_cover_state):
    """Track: Hover({m}) back to the first cover state, Hover({m'}) onward; otherwise Hover(∅)."""
    r = b.state(task)
    if isinstance(spec.strategy, Track):
        again = ctx.create("Hover")
        again.messages.append(ctx.call("GroundMessage", task, spec.strategy.restart_message))
        b.transition(s, again, first_cover_state, fluid=False)
        end = ctx.create("Hover")
        end.messages.append(ctx.call("GroundMessage", task, spec.strategy.end_message))
        b.transition(s, end, r, fluid=False)
    else:
        b.transition(s, ctx.create("Hover"), r, fluid=False)
    return r


@mml2qbl.called_rule()
def NotifyDone(ctx, drone, b, task, r):
    """(r_j, Notify(S(t'), done_j^i), s_{j+1}, ⊥, t, t, t): the drones of the successor tasks and the ground station.

    Returns s_{j+1}, the state the next task starts from."""
    op = ctx.create("Notify")
    for t2 in ctx.succ(task):
        for d in ctx.drones_of(t2):
            q = ctx.resolve(d)
            if q not in op.drones:
                op.drones.append(q)
    op.groundStation = True
    op.message = ctx.call("Done", task, drone)
    nxt = b.state(task)
    b.transition(r, op, nxt, fluid=True)
    return nxt


# ---------------------------------------------------------------------------------------------------------------
# ML rule: back home, land.
# ---------------------------------------------------------------------------------------------------------------
@mml2qbl.called_rule()
def MissionLeaving(ctx, drone, b, s_k):
    """s_k -p-> land, (land, Land, s_f), p = Appr(cp_i, home_i, C)."""
    p = ctx.appr(drone, "", b.cp)
    b.label(s_k, None, "leaving")
    # the way home ends on the ground at home: the drone stops above it and Land descends
    points = [pt for pt in p if pt[2] > 0.0 and not _near(pt, b.cp)]
    land_state = b.state(phase="leaving", name="land")
    if not points:
        b.transition(s_k, ctx.create("NoOp"), land_state, fluid=False)
    for k, pt in enumerate(points):
        last = k == len(points) - 1
        nxt = land_state if last else b.state(phase="leaving")
        b.transition(s_k, b.goto(pt), nxt, fluid=not last)
        s_k = nxt
    ctx.call("MissionLeaving_LAND", b, land_state)


@mml2qbl.called_rule(to={"op": "Land"})
def MissionLeaving_LAND(ctx, b, land_state, op):
    b.transition(land_state, op, b.dbs.finalState, fluid=False)


# ---------------------------------------------------------------------------------------------------------------
# Messages (unique lazy: one per source tuple).
# ---------------------------------------------------------------------------------------------------------------
@mml2qbl.unique_lazy_rule(to={"msg": "Done"})
def Done(ctx, task, drone, msg):
    msg.name = f"done({task.name},{drone.name})"
    msg.task = task.name
    msg.drone = ctx.resolve(drone)
    ctx.inputs["messages_root"].messages.append(msg)


@mml2qbl.unique_lazy_rule(to={"msg": "GroundMessage"})
def GroundMessage(ctx, task, name, msg):
    msg.name = name
    msg.task = task.name
    ctx.inputs["messages_root"].messages.append(msg)
