"""flyaq.simulate: prove a plan by flying it in simulation (FLYAQ paper, section 5).

``flyaq simulate DIR`` flies a ``flyaq transform`` output folder: one simulated ArduCopter per drone
(:mod:`flyaq.sitl`, or external MAVLink vehicles such as ArduPilot SITL), the generated runtime's ground station, and
every drone's generated script as its own process; it records ``telemetry.csv`` and ``events.csv`` for
``flyaq check DIR --telemetry``. ``flyaq demo`` transforms, flies and checks the bundled public-event mission.

Example::

    from flyaq.simulate import simulate
    result = simulate("public_event-plan", speedup=20)
    assert result.code == 0

Scenario files (track messages, targets, faults): :mod:`flyaq.simulate.scenario`.
"""

from .run import SimulationResult, simulate
from .scenario import Scenario, load_scenario, parse_scenario

__all__ = ["simulate", "SimulationResult", "Scenario", "load_scenario", "parse_scenario"]
