"""flyaq's one flight model: the time and energy of every QBL transition from the drone model's parameters.

The plan table (:mod:`flyaq.summary`), the timeline and map (:mod:`flyaq.export.plan`), the exports' speed commands
and ``flyaq check``'s timeline and energy rule (:mod:`flyaq.check.energy`) all read time and energy here; the
simulated vehicle flies by the same parameters and the same power model with its own code, and
``benchmarks/flight.py`` measures how close the estimates are to the flights.

- :mod:`~flyaq.flight.params`: :class:`DroneParams` read from an MML DroneModel (defaults from the metamodel);
- :mod:`~flyaq.flight.motion`: trapezoid speed profiles, landing, yaw;
- :mod:`~flyaq.flight.power`: the power model (battery fraction per second = p / endurance, p = 1 at hover,
  ``1 + (cruisePowerFactor - 1) * min(1, v / cruiseSpeed)`` in forward flight at speed v);
- :mod:`~flyaq.flight.transitions`: a transition as a :class:`Step`, its :class:`Cost`;
- :mod:`~flyaq.flight.timeline`: a drone's timeline with message waits, sorties and battery swaps.

>>> p = DroneParams(cruiseSpeed=8.0)
>>> line, _ = drone_timeline(Route(p, [Step("TakeOff", climb=20.0), Step("Land", altitude=20.0)]), {})
>>> round(line.end, 2), round(line.sorties[0].battery, 4)
(35.5, 0.9704)
"""

from .motion import Profile, landing_seconds, trapezoid, yaw_seconds
from .params import (DroneParams, params_of, read_params, speed_in_force, task_speeds, transition_speed,
                     with_speeds)
from .power import hover_energy, power, profile_energy
from .timeline import Route, Sortie, Span, Timeline, drone_timeline, schedule
from .transitions import ACTION_DWELL, MOVES, PASS_RADIUS, Cost, Step, step_costs

__all__ = ["DroneParams", "params_of", "read_params", "speed_in_force", "with_speeds", "task_speeds",
           "transition_speed", "Profile", "trapezoid",
           "landing_seconds", "yaw_seconds", "power", "profile_energy", "hover_energy", "Step", "Cost",
           "step_costs", "MOVES", "PASS_RADIUS", "ACTION_DWELL", "Route", "Span", "Sortie", "Timeline", "drone_timeline",
           "schedule"]
