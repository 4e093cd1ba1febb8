"""Scenario files of ``flyaq simulate --scenario FILE``: what the world and the ground station do during a run.

A scenario is a JSON object; every key is optional and every time is in vehicle-clock seconds (the clock that runs
``--speedup`` times faster than the wall clock) since the common mission start (:mod:`flyaq.simulate.commonstart`),
the moment every drone begins its mission together, as the plan's times do. The scripts' set-up before it takes
a varying share of vehicle time (tens of seconds at 40x), so a time since the vehicles booted would find a drone
at another point of its mission in every run; nothing of a scenario happens before the start. With the built-in
simulator the clock stops at each scenario time until the ground station has applied it, so a fault at 30 fires
at 30.000 s after the start (the rows of ``events.csv`` keep the vehicle clock since boot: the ``mission start``
row says where the scenario's zero lies)::

    {
      "messages": [                       # the ground station's scripted messages (the track strategy's m, m')
        {"time": 120, "name": "m", "drones": ["d1"]},      # drones: default every drone
        {"time": 300, "name": "found", "kind": "found", "target": "hiker"}   # kind: "ground" (default) or "found"
      ],
      "targets": [                        # search targets in the world; a drone's camera footprint finds them
        {"name": "hiker", "latitude": 42.443, "longitude": 13.556}
      ],
      "faults": [
        {"kind": "kill", "drone": "d2", "time": 60},              # SIGKILL the drone's script at t
        {"kind": "link", "drone": "d1", "time": 40, "duration": 8} # its MAVLink link carries nothing for 8 s
      ],
      "timeouts": {"hover_timeout_s": 60}  # overrides of swarm.json's timeouts for this run
    }

Example::

    sc = load_scenario("scenario.json")
    sc.messages[0].name
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import FlyaqError

__all__ = ["Scenario", "ScriptedMessage", "Target", "Fault", "load_scenario", "parse_scenario"]


@dataclass
class ScriptedMessage:
    time: float
    name: str
    drones: list | None = None
    kind: str = "ground"
    target: str = ""


@dataclass
class Target:
    name: str
    latitude: float
    longitude: float


@dataclass
class Fault:
    kind: str  # "kill" or "link"
    drone: str
    time: float
    duration: float = 0.0


@dataclass
class Scenario:
    messages: list = field(default_factory=list)
    targets: list = field(default_factory=list)
    faults: list = field(default_factory=list)
    timeouts: dict = field(default_factory=dict)


def _num(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FlyaqError(f"scenario {where}: {value!r} is not a number")
    if value != value or value < 0:
        raise FlyaqError(f"scenario {where}: {value!r} must be >= 0")
    return float(value)


def _obj(value, where):
    if not isinstance(value, dict):
        raise FlyaqError(f"scenario {where}: expected an object")
    return value


def _str(value, where):
    if not isinstance(value, str) or not value:
        raise FlyaqError(f"scenario {where}: expected a non-empty string")
    return value


def parse_scenario(data, drones=None) -> Scenario:
    """Validate a scenario object; ``drones`` (ids) checks the drone names it mentions."""
    data = _obj(data, "file")
    unknown = set(data) - {"messages", "targets", "faults", "timeouts", "description"}
    if unknown:
        raise FlyaqError(f"scenario: unknown key(s) {', '.join(sorted(unknown))}")
    known = set(drones) if drones is not None else None

    def drone(value, where):
        name = _str(value, where)
        if known is not None and name not in known:
            raise FlyaqError(f"scenario {where}: no drone '{name}' in the swarm ({', '.join(sorted(known))})")
        return name

    sc = Scenario()
    for i, m in enumerate(data.get("messages") or []):
        w = f"messages[{i}]"
        m = _obj(m, w)
        kind = m.get("kind", "ground")
        if kind not in ("ground", "found"):
            raise FlyaqError(f"scenario {w}.kind: '{kind}' is not 'ground' or 'found'")
        ds = m.get("drones")
        if ds is not None:
            if not isinstance(ds, list):
                raise FlyaqError(f"scenario {w}.drones: expected a list of drone names")
            ds = [drone(d, f"{w}.drones") for d in ds]
        name = m.get("name", "found" if kind == "found" else None)
        sc.messages.append(ScriptedMessage(_num(m.get("time"), f"{w}.time"), _str(name, f"{w}.name"), ds, kind,
                                           str(m.get("target", ""))))
    for i, t in enumerate(data.get("targets") or []):
        w = f"targets[{i}]"
        t = _obj(t, w)
        lat, lon = t.get("latitude"), t.get("longitude")
        if not isinstance(lat, (int, float)) or not -90 <= lat <= 90:
            raise FlyaqError(f"scenario {w}.latitude: expected degrees in [-90, 90]")
        if not isinstance(lon, (int, float)) or not -180 <= lon <= 180:
            raise FlyaqError(f"scenario {w}.longitude: expected degrees in [-180, 180]")
        sc.targets.append(Target(_str(t.get("name"), f"{w}.name"), float(lat), float(lon)))
    for i, f in enumerate(data.get("faults") or []):
        w = f"faults[{i}]"
        f = _obj(f, w)
        kind = f.get("kind")
        if kind not in ("kill", "link"):
            raise FlyaqError(f"scenario {w}.kind: expected 'kill' or 'link'")
        dur = _num(f.get("duration"), f"{w}.duration") if kind == "link" else 0.0
        if kind == "link" and dur <= 0:
            raise FlyaqError(f"scenario {w}.duration: a link fault needs a duration > 0")
        sc.faults.append(Fault(kind, drone(f.get("drone"), f"{w}.drone"), _num(f.get("time"), f"{w}.time"), dur))
    for k, v in _obj(data.get("timeouts") or {}, "timeouts").items():
        sc.timeouts[str(k)] = _num(v, f"timeouts.{k}")
    sc.messages.sort(key=lambda m: m.time)
    return sc


def load_scenario(path, drones=None) -> Scenario:
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FlyaqError(f"{path}: cannot read the scenario: {exc.strerror}") from None
    except ValueError as exc:
        raise FlyaqError(f"{path}: not JSON: {exc}") from None
    try:
        return parse_scenario(data, drones)
    except FlyaqError as exc:
        raise FlyaqError(f"{path}: {exc}") from None
