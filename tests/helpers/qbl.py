"""QBL plans built in code with ModelSet().create (no transformation involved), and checks of generated scripts."""

from __future__ import annotations

import ast

from pyflakes.api import check as pyflakes_check
from pyflakes.reporter import Reporter

from flyaq.resources import ModelSet

__all__ = ["Q", "build_mission", "flakes", "calls", "chain_ops"]


class Q:
    """Small builder of QBL elements, in ``ms`` (a new ModelSet: 0.25 s of metamodel loading) or a given one."""

    def __init__(self, ms=None):
        self.ms = ms if ms is not None else ModelSet()
        self.kept = {}

    def __call__(self, cls, **kw):
        return self.ms.create("qbl", cls, **kw)

    def coord(self, lat, lon, alt=None):
        kw = {"latitude": lat, "longitude": lon}
        if alt is not None:
            kw["altitude"] = alt
        return self("Coordinate", **kw)

    def t(self, src, op, dst, *, action=None, fluid=False, og=None, ag=None):
        # unset guards are t; actions and guards live in the DBS (``kept``), transitions refer to them
        extra = {k: v for k, v in (("action", action), ("operationGuard", og), ("actionGuard", ag)) if v is not None}
        return self("Transition", source=src, target=dst, operation=op, fluid=fluid, **extra)

    def keep(self, kind, obj):
        self.kept.setdefault(kind, []).append(obj)
        return obj

    def photo(self, name="photo"):
        return self.keep("actions", self("Action", name=name, commands=[
            self("MavCommand", label="DO_DIGICAM_CONTROL", command=203, params=[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
            self("MavCommand", label="IMAGE_START_CAPTURE", command=2000, params=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
                                                                                  0.0])]))

    def not_found(self, target):
        return self.keep("guards", self("Not", operand=self("Found", target=target)))


def build_mission(names=None, ms=None):
    """Two drones; d1 flies take-off, approach (fluid, fluid, non-fluid), Hover(done of d2), two photo GoTos and a
    HeadTo under Not(Found(tg)), the NotifyTrack pair, Notify(d2 + ground), the way home (fluid, non-fluid), Land.
    ``names`` overrides the model strings (drone, task, state, target, message, action names); ``ms``: the
    ModelSet to build in (many missions built in one share its metamodels; each is a root of its own)."""
    n = {"d1": "d1", "d2": "d2", "task": "PGT", "target": "tg", "m": "m", "m2": "m_prime", "done1": "done_PGT_d1",
         "done2": "done_T0_d2", "action": "photo", "state": "v", "mission": "parking", "report": "hotspot"}
    n.update(names or {})
    q = Q(ms)
    d1 = q("Drone", name=n["d1"], home=q.coord(44.0, 11.0))
    d2 = q("Drone", name=n["d2"], home=q.coord(44.0001, 11.0))
    done1 = q("Done", name=n["done1"], task=n["task"], drone=d1)
    done2 = q("Done", name=n["done2"], task="T0", drone=d2)
    m = q("GroundMessage", name=n["m"], task=n["task"])
    m2 = q("GroundMessage", name=n["m2"], task=n["task"])

    def S(label, task="", phase="task"):
        return q("State", name=f"{n['state']}{label}", task=task, phase=phase)

    s0, s1, s2, s3 = S("s0", phase="entering"), S("s1", n["task"]), S("s2", n["task"]), S("s3", n["task"])
    v1, c1, c2, c3, c4, r1 = (S(x, n["task"]) for x in ("v1", "c1", "c2", "c3", "c4", "r1"))
    h1, h2, land, sf = S("h1", phase="leaving"), S("h2", phase="leaving"), S("land", phase="leaving"), S("sf")
    tg = n["target"]
    report = q.keep("actions", q("Action", name=n["action"] + "-report", commands=[q("Report", text=n["report"])]))
    tr = [
        q.t(s0, q("TakeOff", altitude=20.0), s1),
        q.t(s1, q("GoTo", position=q.coord(44.001, 11.001, 20.0)), s2, fluid=True),
        q.t(s2, q("GoTo", position=q.coord(44.002, 11.001, 20.0)), s3, fluid=True),
        q.t(s3, q("GoTo", position=q.coord(44.002, 11.002, 20.0)), v1, fluid=False),
        q.t(v1, q("Hover", messages=[done2]), c1),
        q.t(c1, q("GoTo", position=q.coord(44.002, 11.002, 20.0), heading=90.0), c2, action=q.photo(n["action"]),
            og=q.not_found(tg), ag=q.not_found(tg)),
        q.t(c2, q("GoTo", position=q.coord(44.0025, 11.002, 20.0)), c3, action=q.photo(n["action"]),
            og=q.not_found(tg), ag=q.not_found(tg)),
        q.t(c3, q("HeadTo", angle=90), c4, action=report, og=q.not_found(tg), ag=q.not_found(tg)),
        q.t(c4, q("Hover", messages=[m]), c1),
        q.t(c4, q("Hover", messages=[m2]), r1),
        q.t(r1, q("Notify", drones=[d2], groundStation=True, message=done1), h1, fluid=True),
        q.t(h1, q("GoTo", position=q.coord(44.0005, 11.0, 20.0)), h2, fluid=True),
        q.t(h2, q("GoTo", position=q.coord(44.0, 11.0, 20.0)), land),
        q.t(land, q("Land"), sf),
    ]
    dbs1 = q("DroneBehaviourSpecification", drone=d1, states=[s0, s1, s2, s3, v1, c1, c2, c3, c4, r1, h1, h2, land,
                                                               sf],
             transitions=tr, initialState=s0, finalState=sf, **q.kept)
    e0, e1, e2, e3 = (q("State", name=f"e{i}") for i in range(4))
    dbs2 = q("DroneBehaviourSpecification", drone=d2, states=[e0, e1, e2, e3], initialState=e0, finalState=e3,
             transitions=[q.t(e0, q("TakeOff", altitude=15.0), e1),
                          q.t(e1, q("Notify", drones=[d1], message=done2), e2),
                          q.t(e2, q("Land"), e3)])
    root = q("BehaviourModel", mission=n["mission"], drones=[d1, d2], messages=[done1, done2, m, m2],
             behaviours=[dbs1, dbs2])
    return root


def flakes(path):
    import io

    out, err = io.StringIO(), io.StringIO()
    n = pyflakes_check(path.read_text(), str(path), Reporter(out, err))
    return n, out.getvalue() + err.getvalue()


def calls(tree, attr):
    """Calls ``m.<attr>(...)`` in a module's AST."""
    found = [c for c in ast.walk(tree) if isinstance(c, ast.Call) and isinstance(c.func, ast.Attribute)
             and c.func.attr == attr]
    return sorted(found, key=lambda c: (c.lineno, c.col_offset))


def chain_ops(dbs, limit=None):
    """The operations of a DBS that is a chain, in flight order from its initial state (at most ``limit``)."""
    out, s = [], dbs.initialState
    by_source = {id(t.source): t for t in dbs.transitions}
    while id(s) in by_source and (limit is None or len(out) < limit):
        t = by_source[id(s)]
        out.append(t.operation)
        s = t.target
    return out
