"""One table of mission-safety defaults (flyaq.safety), read from the metamodel; the planner and the validator
use it, and the independent checker's own table holds the same documented numbers."""

from helpers import EXAMPLES

from flyaq import safety, validate
from flyaq.check import plan as checker
from flyaq.planning import Planner
from flyaq.transform import complete_graph

DOCUMENTED = {"safetyMargin": 2.0, "minSeparation": 5.0, "ceiling": 120.0}  # flyaq.safety's docstring, metres


def test_the_defaults_are_the_metamodels(ws):
    cls = ws.models.mml.getEClassifier("SafetyParameters")
    from_pyecore = {k: float(cls.findEStructuralFeature(k).get_default_value()) for k in DOCUMENTED}
    assert dict(safety.DEFAULTS) == from_pyecore == DOCUMENTED


def test_the_checker_keeps_its_own_table_with_the_same_numbers():
    assert checker.DEFAULTS is not safety.DEFAULTS
    assert dict(checker.DEFAULTS) == dict(safety.DEFAULTS)


def test_planner_and_validator_read_the_one_table(ws):
    assert validate.SAFETY_DEFAULTS is safety.DEFAULTS
    mission = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    complete_graph(ws, mission)
    s = mission.safety
    assert Planner(ws, mission).safety == safety.Safety(s.safetyMargin, s.minSeparation, s.ceiling)
    mission.safety = None  # a mission without SafetyParameters is planned with the defaults
    assert Planner(ws, mission).safety == safety.Safety(2.0, 5.0, 120.0)
