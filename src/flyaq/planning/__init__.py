"""The geometric stage before MML2QBL: run Divide, Appr and Cover for the whole mission and record every call.

The paper's rules call Divide, Appr and Cover while they build each drone's behaviour (section 3.3); its ATL
implementation reads their results from the Divide, Appr and Cover models (Listing 1). This package produces those
models:

* :mod:`~flyaq.planning.planner`: the mission walk (:class:`Planner`, :func:`plan_mission`);
* :mod:`~flyaq.planning.waves`: tasks that share no drone planned on two cores;
* :mod:`~flyaq.planning.record`: the plan recorded as the Divide, Appr and Cover models, in WGS84;
* :mod:`~flyaq.planning.graph`, :mod:`~flyaq.planning.model`, :mod:`~flyaq.planning.local`,
  :mod:`~flyaq.planning.separation`: the dependency graph, the plan's data, the local frame, the final check of
  the cover paths.

The geometric fix-ups the planner runs around the algorithms are public functions of :mod:`flyaq.geometry`
(``cuts``, ``lines``, ``entry``), composed as the steps of :mod:`flyaq.geometry.stages`.
"""

# the private names older callers (tests) import: the fix-ups are public functions of flyaq.geometry now
from ..geometry.cuts import keep_off_cuts as _keep_off_cuts, trim_slivers as _trim_slivers  # noqa: F401
from ..geometry.entry import entry_route as _entry_route  # noqa: F401
from ..geometry.lines import with_bends as _with_bends  # noqa: F401
from .graph import MissionGraph, mission_graph
from .local import cover_estimate, in_wgs84, local_obstacles, local_zone
from .model import DronePlan, Plan, TaskLeg
from .planner import Planner, plan_mission
from .record import record_plan
from .separation import check_cover_separation
from .waves import PARALLEL_MIN_POINTS, plan_wave, task_waves

__all__ = ["MissionGraph", "Plan", "DronePlan", "TaskLeg", "Planner", "plan_mission", "record_plan",
           "mission_graph", "task_waves", "plan_wave", "check_cover_separation", "cover_estimate", "in_wgs84",
           "local_zone", "local_obstacles", "PARALLEL_MIN_POINTS"]
