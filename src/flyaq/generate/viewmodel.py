"""View model of the QBL -> drone script generation: every decision is made here, the templates only print.

For each DroneBehaviourSpecification (FLYAQ paper, section 3.2, Definition 6: DBS = (S, OP, Delta, s0, sf)) it builds
one :class:`ScriptView`: states in model order, one :class:`StateView` per state with its outgoing transitions, each
operation mapped to the name of its template (``goto.j2``...) and to plain data (coordinates as floats, guards as
tuples such as ``('not', ('found', 'tg'))``, message names, drone ids). Model strings stay data: templates print
them through the ``py`` filter (an ASCII ``repr``), never as identifiers.

>>> from flyaq.resources import ModelSet
>>> ms = ModelSet(); q = lambda n, **kw: ms.create('qbl', n, **kw)
>>> d = q('Drone', name='d1', home=q('Coordinate', latitude=44.0, longitude=11.0))
>>> s0, s1 = q('State', name='s0'), q('State', name='sf')
>>> t = q('Transition', source=s0, target=s1, operation=q('TakeOff', altitude=10.0),
...       operationGuard=q('True'), actionGuard=q('True'))
>>> dbs = q('DroneBehaviourSpecification', drone=d, states=[s0, s1], transitions=[t], initialState=s0, finalState=s1)
>>> vm = build(q('BehaviourModel', mission='m', drones=[d], behaviours=[dbs]))
>>> vm.scripts[0].states[0].transitions[0].op.template, vm.scripts[0].states[0].transitions[0].op.altitude
('takeoff.j2', 10.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..generators.runtime.flyaq_runtime import DEFAULT_TIMEOUTS as RUNTIME_TIMEOUTS
from ..errors import FlyaqError
from ..flight.runs import run_ends
from ..fresh import value_of
from ..paths import element_path
from .naming import comment_label, safe_name

__all__ = ["DroneView", "OpView", "ActionView", "TransitionView", "StateView", "ScriptView", "SwarmView", "build",
           "compile_guard", "DEFAULT_ACTIONS", "ModelView"]

# Actions whose QBL element carries no command get the usual MAVLink commands (label, command id, params).
DEFAULT_ACTIONS = {
    ("photo", "instant"): [("DO_DIGICAM_CONTROL", 203, (0, 0, 0, 0, 1, 0, 0)),
                           ("IMAGE_START_CAPTURE", 2000, (0, 0, 1, 0, 0, 0, 0))],
    ("video", "start"): [("VIDEO_START_CAPTURE", 2500, (0, 0, 0, 0, 0, 0, 0))],
    ("video", "stop"): [("VIDEO_STOP_CAPTURE", 2501, (0, 0, 0, 0, 0, 0, 0))],
}


@dataclass
class DroneView:
    id: str  # safe file stem, also the messaging address
    name: str  # the model's name, data only
    index: int
    sysid: int
    connect: str
    endpoint: str
    script: str | None = None  # "scripts/<id>.py" when the drone has a behaviour
    home: tuple | None = None


@dataclass
class OpView:
    template: str
    kind: str
    latitude: float | None = None
    longitude: float | None = None
    altitude: float | None = None
    heading: float | None = None
    angle: int | None = None
    fluid: bool = False
    messages: list = field(default_factory=list)  # Hover: message names
    drones: list = field(default_factory=list)  # Notify: drone ids
    ground: bool = False
    message: str | None = None
    data: dict | None = None
    take_off_at: float | None = None  # Hover: a wait on the ground's scheduled take-off time (QBL takeOffAt)
    timeout: float | None = None  # Hover: seconds it may wait in the air (QBL timeout; None: the swarm file's)
    seconds: float | None = None  # Hover: a battery swap's seconds on the ground (QBL duration)
    # fly.j2 (a fluid GoTo of a straight run, flyaq.flight.runs): the previous point of the leg (None: where the
    # drone is) and the run's end the vehicle is commanded toward, each (lat, lon, alt)
    start: tuple | None = None
    toward: tuple | None = None
    turn: bool = False  # fly.j2: a corner where the drone turns onto a straight run (it comes onto it slowly)


@dataclass
class ActionView:
    template: str
    name: str
    phase: str
    commands: list  # [('mav', id, (7 floats)) | ('report', text)]
    photo: bool
    in_flight: bool = False  # after a GoTo flown through (fly.j2): a photo is taken at once, where the point was passed


@dataclass
class TransitionView:
    target: int
    target_label: str
    op: OpView
    action: ActionView | None
    fluid: bool
    op_guard: tuple | None  # None: always true
    act_guard: tuple | None


@dataclass
class StateView:
    index: int
    func: str
    name: str
    task: str
    phase: str
    label: str
    task_label: str
    template: str  # state.j2 (sequential) or choice.j2 (Hover alternatives) or final.j2
    transitions: list
    alternatives: list = field(default_factory=list)  # choice.j2: one list of message names per transition


@dataclass
class ScriptView:
    drone: DroneView
    mission: str
    states: list
    initial: int
    final: int
    file_name: str
    counts: dict


@dataclass
class SwarmView:
    mission: str
    drones: list
    scripts: list
    ground_endpoint: str
    timeouts: dict
    goto_method: str

    def to_json(self) -> dict:
        return {
            "format": "flyaq-swarm/1",
            "mission": self.mission,
            "goto_method": self.goto_method,
            "queue_dir": "scripts/.queues",
            "ground_station": {"name": "ground", "endpoint": self.ground_endpoint},
            "timeouts": dict(self.timeouts),
            "drones": [
                {"id": d.id, "name": d.name, "index": d.index, "sysid": d.sysid, "connect": d.connect,
                 "endpoint": d.endpoint, "script": d.script,
                 "home": None if d.home is None else {"latitude": d.home[0], "longitude": d.home[1]}}
                for d in self.drones
            ],
        }


DEFAULT_SWARM = {
    "host": "127.0.0.1",
    "mavlink_host": "127.0.0.1",
    "mavlink_port_base": 5760,
    "mavlink_port_step": 10,
    "endpoint_port_base": 7100,
    "ground_endpoint": "127.0.0.1:7099",
    "goto_method": "mission_item",
    # the scripts' own defaults, so swarm.json lists every timeout they use with the value they would assume
    "timeouts": dict(RUNTIME_TIMEOUTS),
}


def _err(obj, text):
    return FlyaqError(f"{element_path(obj)}: {text}")


def _float(obj, value, what):
    if type(value) is float and math.isfinite(value):  # what float() below returns (the same object)
        return value
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise _err(obj, f"{what} is not a number") from None
    if not math.isfinite(f):
        raise _err(obj, f"{what} is not finite")
    return f


def _str(value) -> str:
    return "" if value is None else str(value)


def _enum(value, default: str) -> str:
    if value is None:
        return default
    return str(getattr(value, "name", value)) or default


def compile_guard(f):
    """A QBL Formula as nested tuples; None for a missing formula (treated as true)."""
    if f is None:
        return ("true",)
    cls = f.eClass.name
    if cls == "True":
        return ("true",)
    if cls == "False":
        return ("false",)
    if cls == "Not":
        inner = compile_guard(f.operand)
        if inner == ("true",):
            return ("false",)
        if inner == ("false",):
            return ("true",)
        return ("not", inner)
    if cls in ("And", "Or"):
        return (cls.lower(), tuple(compile_guard(x) for x in f.operands))
    if cls == "Found":
        return ("found", _str(f.target))
    raise _err(f, f"unknown formula {cls}")


class _Features(dict):
    """EStructuralFeature objects by (EClass, name), so ``eIsSet`` is not a search of the class's features each time."""

    def __missing__(self, key):
        feature = self[key] = key[0].findEStructuralFeature(key[1])
        return feature

    def is_set(self, obj, name) -> bool:
        feature = self[obj.eClass, name]
        return obj.eIsSet(name if feature is None else feature)


def _coord(obj, c, what, features=None):
    if c is None:
        raise _err(obj, f"{what} has no position")
    lat = _float(c, value_of(c, "latitude"), "latitude")
    lon = _float(c, value_of(c, "longitude"), "longitude")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise _err(c, "coordinate out of range")
    is_set = c.eIsSet("altitude") if features is None else features.is_set(c, "altitude")
    alt = _float(c, value_of(c, "altitude"), "altitude") if is_set else None
    return lat, lon, alt


def _op(t, drone_ids, fluid=None, features=None) -> OpView:
    op = value_of(t, "operation")
    if op is None:
        raise _err(t, "transition has no operation")
    cls = op.eClass.name
    if fluid is None:
        fluid = bool(t.fluid)
    if features is None:
        features = _Features()
    if cls == "GoTo":  # nine operations in ten
        lat, lon, alt = _coord(op, value_of(op, "position"), "GoTo", features)
        heading = _float(op, value_of(op, "heading"), "heading") % 360.0 if features.is_set(op, "heading") else None
        return OpView("goto.j2", "goto", latitude=lat, longitude=lon, altitude=alt, heading=heading, fluid=fluid)
    if cls == "NoOp":
        return OpView("noop.j2", "noop")
    if cls == "TakeOff":
        alt = _float(op, op.altitude, "altitude")
        if alt <= 0:
            return OpView("noop.j2", "noop")
        return OpView("takeoff.j2", "takeoff", altitude=alt)
    if cls == "Land":
        return OpView("land.j2", "land")
    if cls == "Hover":
        names = list(dict.fromkeys(_str(m.name) for m in op.messages))
        if op.eIsSet("duration"):  # landed between two sorties: the battery swap (mml2qbl's SortieBreak)
            return OpView("swap.j2", "hover", seconds=_float(op, op.duration, "duration"))
        if not names:
            return OpView("noop.j2", "noop")
        if op.eIsSet("takeOffAt"):  # the drone waits on the ground, disarmed (transformations.schedule)
            return OpView("groundwait.j2", "hover", messages=names,
                          take_off_at=_float(op, op.takeOffAt, "takeOffAt"))
        timeout = _float(op, op.timeout, "timeout") if op.eIsSet("timeout") else None
        return OpView("hover.j2", "hover", messages=names, timeout=timeout)
    if cls == "HeadTo":
        angle = int(op.angle or 0) % 360
        return OpView("headto.j2", "headto", angle=angle)
    if cls == "Notify":
        if op.message is None:
            raise _err(op, "Notify has no message")
        ids = []
        for d in op.drones:
            if d not in drone_ids:
                raise _err(op, "Notify names a drone that is not in the model")
            ids.append(drone_ids[d])
        ground = bool(op.groundStation)
        if not ids and not ground:
            return OpView("noop.j2", "noop")
        msg = op.message
        data = {"message_class": msg.eClass.name}
        if msg.eClass.name == "Done":
            data["task"] = _str(msg.task)
            data["drone"] = drone_ids.get(msg.drone) if msg.drone is not None else None
        elif msg.eClass.findEStructuralFeature("task") is not None:
            data["task"] = _str(msg.task)
        return OpView("notify.j2", "notify", drones=ids, ground=ground, message=_str(msg.name), data=data)
    raise _err(op, f"no template for operation {cls}")


def _action(a) -> ActionView | None:
    if a is None:
        return None
    name = _str(a.name)
    phase = _enum(a.phase, "instant")
    commands = []
    photo = False
    model_commands = a.commands
    for c in model_commands:
        cls = c.eClass.name
        if cls == "MavCommand":
            params = [_float(c, p, "parameter") for p in c.params][:7]
            params += [0.0] * (7 - len(params))
            cmd = int(c.command)
            if cmd in (203, 2000):
                photo = True
            commands.append(("mav", cmd, tuple(params)))
        elif cls == "Report":
            commands.append(("report", _str(c.text)))
        else:
            raise _err(c, f"no template for command {cls}")
    if not model_commands:
        default = DEFAULT_ACTIONS.get((name.strip().lower(), phase))
        if default is not None:
            commands = [("mav", cid, tuple(float(x) for x in p)) for _, cid, p in default]
            photo = name.strip().lower() == "photo"
    return ActionView("action.j2", name, phase, commands, photo)


def _state_template(source, outgoing, final):
    """``outgoing``: (transition, target) pairs."""
    if source is final:
        return "final.j2"
    if len(outgoing) == 1:
        return "state.j2"
    if outgoing and all(t.operation is not None and t.operation.eClass.name == "Hover" for t, _ in outgoing):
        return "choice.j2"
    if not outgoing:
        raise _err(source, "state has no outgoing transition and is not the final state")
    raise _err(source, f"state has {len(outgoing)} outgoing transitions that are not all Hover (a choice)")


def _script(dbs, drone: DroneView, mission: str, drone_ids) -> ScriptView:
    states = list(dbs.states)
    if not states:
        raise _err(dbs, "the behaviour has no states")
    index = {id(s): i for i, s in enumerate(states)}
    for s, what in ((dbs.initialState, "initial"), (dbs.finalState, "final")):
        if s is None or id(s) not in index:
            raise _err(dbs, f"the {what} state is missing or not among the states")
    outgoing = {i: [] for i in range(len(states))}
    for t in dbs.transitions:
        source, target = value_of(t, "source"), value_of(t, "target")
        if source is None or target is None or id(source) not in index or id(target) not in index:
            raise _err(t, "transition source or target is not a state of this behaviour")
        outgoing[index[id(source)]].append((t, target))
    # each state's name and label once: a state is the target of a transition as often as the source of one
    names = [value_of(s, "name") for s in states]
    labels = [comment_label(name) for name in names]
    features = _Features()
    final_state = dbs.finalState
    views = []
    counts = {"goto": 0, "headto": 0, "hover": 0, "notify": 0, "takeoff": 0, "land": 0, "noop": 0, "photo": 0,
              "action": 0, "choice": 0}
    # a behaviour keeps each action and guard formula once, referred to by many transitions: one view of each
    actions, guards = {}, {}

    def action_view(a, in_flight=False):
        view = actions.get((id(a), in_flight))
        if view is None:
            made = _action(a)
            if made is not None and in_flight:
                made.in_flight = True
            view = actions[(id(a), in_flight)] = (made, a)  # the element kept, so its id stays its own
        return view[0]

    def guard(f):
        entry = guards.get(id(f))
        if entry is None:
            g = compile_guard(f)
            entry = guards[id(f)] = (None if g == ("true",) else g, f)
        return entry[0]

    for i, s in enumerate(states):
        outs = outgoing[i]
        template = _state_template(s, outs, final_state)
        tviews = []
        for t, target in outs:
            fluid = bool(value_of(t, "fluid"))
            op = _op(t, drone_ids, fluid, features)
            act = action_view(value_of(t, "action"))
            counts[op.kind] += 1
            if act is not None:
                counts["action"] += 1
                counts["photo"] += int(act.photo and act.phase == "instant")
            ti = index[id(target)]
            tviews.append(TransitionView(
                target=ti, target_label=labels[ti], op=op, action=act,
                fluid=fluid, op_guard=guard(value_of(t, "operationGuard")),
                act_guard=guard(value_of(t, "actionGuard"))))
        alternatives = []
        if template == "choice.j2":
            counts["hover"] -= len(tviews)
            counts["choice"] += 1
            alternatives = [list(tv.op.messages) for tv in tviews]
        phase = _enum(value_of(s, "phase"), "task")
        name, task = names[i], value_of(s, "task")
        views.append(StateView(
            index=i, func=f"state_{i}", name=_str(name), task=_str(task), phase=phase,
            label=labels[i], task_label=comment_label(task), template=template,
            transitions=tviews, alternatives=alternatives))
    _fly_through(views, index[id(dbs.initialState)], [_state_task(s) for s in states], action_view,
                 [[value_of(t, "action") for t, _ in outgoing[i]] for i in range(len(states))])
    return ScriptView(drone=drone, mission=mission, states=views, initial=index[id(dbs.initialState)],
                      final=index[id(dbs.finalState)], file_name=f"{drone.id}.py", counts=counts)


def _state_task(state) -> str:
    return _str(value_of(state, "task"))


def _chains(views, initial):
    """The rows of consecutive GoTo transitions in flight order: [(state index, transition view)], walked from the
    initial state through the states of one transition (a choice's alternatives each start a row of their own)."""
    chains, seen, todo = [], set(), [initial]
    while todo:
        i = todo.pop()
        row = []
        while i not in seen:
            seen.add(i)
            tvs = views[i].transitions
            if len(tvs) != 1 or tvs[0].op.kind != "goto":
                if row:
                    chains.append(row)
                row = []
                todo.extend(tv.target for tv in tvs[1:])
                if not tvs:
                    break
            else:
                row.append((i, tvs[0]))
            i = tvs[0].target
        if row:
            chains.append(row)
    return chains


def _fly_through(views, initial, tasks, action_view, actions):
    """Mark the fluid GoTos the drone flies through (fly.j2): those inside a straight run or starting one
    (flyaq.flight.runs.run_ends, the one rule the flight model reads too) and those whose photo is taken in
    flight; each gets the previous point and the run's end, and its photo action the in-flight view. The speed of
    a leg is its state's task (a task has one speed in force), so a run never spans two tasks."""
    for row in _chains(views, initial):
        ops = [tv.op for _, tv in row]
        if any(op.altitude is None for op in ops):
            continue
        lat0, lon0 = ops[0].latitude, ops[0].longitude
        k = math.cos(math.radians(lat0))
        pts = [((op.longitude - lon0) * k * 111_320.0, (op.latitude - lat0) * 111_320.0, op.altitude) for op in ops]
        fluid = [tv.fluid for _, tv in row]
        ends = run_ends(pts, fluid, [tasks[i] for i, _ in row])
        for j, (i, tv) in enumerate(row):
            act = tv.action
            photo = act is not None and act.photo and act.phase == "instant"
            starts_run = j + 1 < len(row) and ends[j + 1] != j + 1
            if not fluid[j] or not (photo or ends[j] != j or starts_run):
                continue
            op, end = tv.op, ops[ends[j]]
            op.template = "fly.j2"
            op.toward = (end.latitude, end.longitude, end.altitude)
            op.turn = starts_run and ends[j] == j
            if j > 0:
                op.start = (ops[j - 1].latitude, ops[j - 1].longitude, ops[j - 1].altitude)
            if photo:
                tv.action = action_view(actions[i][0], True)


def build(root, swarm: dict | None = None, *, behaviours=None) -> "ModelView":
    """The view model of a QBL BehaviourModel; ``swarm`` overrides DEFAULT_SWARM entries (and its timeouts).
    ``behaviours``: the indices (in model order) of the behaviours whose scripts to build (default all; every
    drone and the swarm are described either way), so two processes can build half each."""
    if root is None or root.eClass.name != "BehaviourModel":
        raise FlyaqError("the QBL model's root is not a BehaviourModel")
    cfg = dict(DEFAULT_SWARM)
    cfg["timeouts"] = dict(DEFAULT_SWARM["timeouts"])
    for k, v in (swarm or {}).items():
        if k == "timeouts":
            cfg["timeouts"].update({tk: float(tv) for tk, tv in v.items()})
        else:
            cfg[k] = v
    drones = list(root.drones)
    for dbs in root.behaviours:
        if dbs.drone is None:
            raise _err(dbs, "the behaviour has no drone")
        if dbs.drone not in drones:
            drones.append(dbs.drone)
    used: set = set()
    drone_views = {}
    for i, d in enumerate(drones):
        ident = safe_name(_str(d.name), used)
        home = None
        if d.home is not None:
            home = _coord(d, d.home, "home")[:2]
        drone_views[d] = DroneView(
            id=ident, name=_str(d.name), index=i, sysid=i + 1,
            connect=f"tcp:{cfg['mavlink_host']}:{int(cfg['mavlink_port_base']) + int(cfg['mavlink_port_step']) * i}",
            endpoint=f"{cfg['host']}:{int(cfg['endpoint_port_base']) + i}", home=home)
    drone_ids = {d: v.id for d, v in drone_views.items()}
    scripts = []
    seen = set()
    wanted = None if behaviours is None else set(behaviours)
    for k, dbs in enumerate(root.behaviours):
        if dbs.drone in seen:
            raise _err(dbs, "a second behaviour for the same drone")
        seen.add(dbs.drone)
        dv = drone_views[dbs.drone]
        dv.script = f"scripts/{dv.id}.py"
        if wanted is None or k in wanted:
            scripts.append(_script(dbs, dv, _str(root.mission), drone_ids))
    sv = SwarmView(mission=_str(root.mission), drones=list(drone_views.values()), scripts=scripts,
                   ground_endpoint=str(cfg["ground_endpoint"]), timeouts=cfg["timeouts"],
                   goto_method=str(cfg["goto_method"]))
    return ModelView(swarm=sv, scripts=scripts)


@dataclass
class ModelView:
    swarm: SwarmView
    scripts: list
