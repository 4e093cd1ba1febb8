"""What the ground station needs to release the drones waiting for a lost one: the mission's policy and every
drone's messages.

When a drone dies (its script exits with an error or is killed, or its failsafe abandons the mission), the drones
that wait for its done messages would hover until their own timeout. The ground station knows better: it sends each
of them a ``lost`` message naming the dead drone, the messages it will never send, and the mission's
``onDroneLost`` policy (MML ``Mission.onDroneLost``: ``return``, the default, brings them home by their return
route; ``continue`` treats the dead drone's messages as received). Both are read from the plan's models as plain
XML (no metamodel loading: the run must start fast).

Example::

    policy = drone_lost_policy("plan/")            # 'return' or 'continue'
    sends = messages_by_drone("plan/")             # {'d1': ['done(PGT,d1)'], ...}
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["drone_lost_policy", "messages_by_drone", "POLICIES"]

POLICIES = ("return", "continue")


def _root(path):
    from lxml import etree

    from ..models.xmlsafe import SAFE_PARSER  # no DTD, no entities, no network: the plan is untrusted input

    return etree.parse(str(path), SAFE_PARSER).getroot()


def drone_lost_policy(plan_dir) -> str:
    """The mission's ``onDroneLost`` ('return' when unset, or when the attribute holds anything else)."""
    try:
        value = _root(Path(plan_dir) / "mission.xmi").get("onDroneLost")
    except Exception:
        return "return"
    return value if value in POLICIES else "return"


def messages_by_drone(plan_dir) -> dict:
    """Drone name -> the names of the done messages it sends (``qbl:Done`` elements of ``mission.qbl.xmi``)."""
    try:
        root = _root(Path(plan_dir) / "mission.qbl.xmi")
    except Exception:
        return {}
    names = [d.get("name") for d in root.iter("drones")]
    out = {}
    for m in root.iter("messages"):
        ref = m.get("drone") or ""
        if "@drones." not in ref:
            continue
        try:
            drone = names[int(ref.rsplit(".", 1)[1])]
        except (ValueError, IndexError):
            continue
        if drone is not None and m.get("name"):
            out.setdefault(drone, []).append(m.get("name"))
    return out
