"""The mission-safety defaults, in one place: what a mission without ``SafetyParameters`` (or without one of its
numbers) is planned and validated with.

The numbers are the metamodel's own: the ``defaultValueLiteral`` of the EAttributes of ``SafetyParameters`` in
``metamodels/mml.ecore``, read when this module is imported, so the planner, the validator and a model loaded
with pyecore (which falls back on the same defaults for an unset attribute) cannot drift apart. Documented
values, in metres:

* ``safetyMargin`` 2.0: the paper's epsilon, added to a drone's maximum side length to enlarge every obstacle;
* ``minSeparation`` 5.0: the least distance between two drones;
* ``ceiling`` 120.0: the highest altitude above take-off any drone may reach.

The independent checker (:mod:`flyaq.check.plan`) keeps its own table on purpose (it shares no code with the
planner); a test compares its numbers with these.

>>> dict(DEFAULTS)
{'safetyMargin': 2.0, 'minSeparation': 5.0, 'ceiling': 120.0}
>>> of_mission(None)
Safety(margin=2.0, min_separation=5.0, ceiling=120.0)
"""

from __future__ import annotations

import xml.etree.ElementTree as ET  # the package's own metamodel, not untrusted input
from dataclasses import dataclass
from importlib import resources
from types import MappingProxyType

from .errors import FlyaqError

__all__ = ["DEFAULTS", "Safety", "metamodel_defaults", "of_mission"]

_FEATURES = ("safetyMargin", "minSeparation", "ceiling")


def metamodel_defaults() -> dict[str, float]:
    """``{attribute: default}`` of ``SafetyParameters`` read from the installed ``mml.ecore``."""
    source = resources.files("flyaq.metamodels").joinpath("mml.ecore")
    with source.open("rb") as f:
        root = ET.parse(f).getroot()
    cls = next((c for c in root.iter("eClassifiers") if c.get("name") == "SafetyParameters"), None)
    found = {} if cls is None else {a.get("name"): a.get("defaultValueLiteral")
                                    for a in cls.iter("eStructuralFeatures")}
    missing = [k for k in _FEATURES if found.get(k) is None]
    if missing:
        raise FlyaqError(f"mml.ecore: SafetyParameters.{missing[0]} has no default value")
    return {k: float(found[k]) for k in _FEATURES}


#: ``safetyMargin``, ``minSeparation``, ``ceiling`` (metres) as the metamodel defines them (read-only)
DEFAULTS = MappingProxyType(metamodel_defaults())


@dataclass(frozen=True)
class Safety:
    """A mission's safety numbers as the planner uses them, in metres."""

    margin: float
    min_separation: float
    ceiling: float


def of_mission(mission) -> Safety:
    """The safety numbers of ``mission`` (a validated MML mission, or None): its ``SafetyParameters`` (pyecore
    gives the metamodel's default for an unset attribute), or :data:`DEFAULTS` when it has none."""
    s = getattr(mission, "safety", None)
    if s is None:
        return Safety(DEFAULTS["safetyMargin"], DEFAULTS["minSeparation"], DEFAULTS["ceiling"])
    return Safety(s.safetyMargin, s.minSeparation, s.ceiling)
