"""The power model: how much of the battery every second of flight uses.

Battery fraction used per second = ``p / endurance`` (``endurance``: seconds of hover on a full battery), with
``p = 1`` on the ground armed, hovering, climbing or descending, and in forward flight at horizontal speed ``v``
``p = 1 + (cruisePowerFactor - 1) * min(1, v / cruiseSpeed)``. A drone on the ground disarmed draws nothing.
A landing must leave at least ``reserve`` of the battery. The simulator drains its battery by the same formula from
the same parameters (its own code: the checker's verdicts and the vehicle do not share a code path).

>>> from flyaq.flight.params import DroneParams
>>> p = DroneParams(cruisePowerFactor=1.5, endurance=1000.0)
>>> power(p, 0.0), power(p, 2.5), power(p, 10.0)
(1.0, 1.25, 1.5)
>>> from flyaq.flight.motion import trapezoid
>>> round(profile_energy(p, trapezoid(100.0, 5.0, 2.5)), 6)      # 18 s at 1.5 and 4 s at 1.25, / 1000 s
0.032
"""

from __future__ import annotations

__all__ = ["power", "profile_energy", "hover_energy"]


def power(params, v: float) -> float:
    """Power relative to hover at horizontal speed ``v`` m/s (1.0 at rest)."""
    # min(1.0, max(0.0, v) / c) written out, the builtins' comparisons (as in flyaq.flight.motion.trapezoid)
    r = (v if v > 0.0 else 0.0) / params.cruiseSpeed
    return 1.0 + (params.cruisePowerFactor - 1.0) * (r if r < 1.0 else 1.0)


def _ramp(params, v0, v1, t):
    """Integral of power over ``t`` seconds while the speed changes linearly from ``v0`` to ``v1``."""
    if t <= 0.0:
        return 0.0
    c, k = params.cruiseSpeed, params.cruisePowerFactor - 1.0
    lo = v1 if v1 < v0 else v0  # min(v0, v1) and max(v0, v1), the builtins' comparisons
    hi = v1 if v1 > v0 else v0
    if hi <= c:
        return t * (1.0 + k * (lo + hi) / (2.0 * c))
    if lo >= c:
        return t * (1.0 + k)
    f = (c - lo) / (hi - lo)  # the part of the ramp below cruise speed
    return t * f * (1.0 + k * (lo + c) / (2.0 * c)) + t * (1.0 - f) * (1.0 + k)


def profile_energy(params, profile) -> float:
    """Battery fraction used along a horizontal :class:`~flyaq.flight.motion.Profile`."""
    e = (_ramp(params, profile.v_in, profile.peak, profile.t_up) + profile.t_flat * power(params, profile.peak) +
         _ramp(params, profile.peak, profile.v_out, profile.t_down))
    return e / params.endurance


def hover_energy(params, seconds: float) -> float:
    """Battery fraction used in ``seconds`` at hover power (hovering, climbing, descending, armed on the ground)."""
    return (seconds if seconds > 0.0 else 0.0) / params.endurance
