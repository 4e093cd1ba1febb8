"""Kinematic multicopter model: position control with speed, acceleration and yaw-rate limits, plus wind.

The model is what a well-tuned ArduCopter position controller looks like from the outside, not a rigid-body
simulation: the commanded ground velocity points at the target with a speed profile ``min(v_max, sqrt(2 a d))`` (in
its discrete form, so the vehicle brakes in time and never overshoots), and it changes by at most ``accel * dt`` per
step. Wind pushes the vehicle by the part the controller has not learnt yet (a first-order wind estimate, time
constant ``WIND_TAU``), so a gust makes it drift and then recover. Roll and pitch are derived from acceleration and
speed (tilt into the manoeuvre, lean into the wind), limited by ``ANGLE_MAX``.

Positions are north/east metres from the vehicle's home and altitude metres above home; the ground is at
``Body.floor`` (0, flat, unless the vehicle flies over an elevation model: :mod:`flyaq.sitl.terrain`).

Example::

    b = Body(on_ground=False)
    lim = Limits(speed=10, speed_up=2.5, speed_dn=1.5, accel=2.5, accel_z=1.0, yaw_rate=60, angle_max=30)
    for _ in range(200):
        step(b, (0.0, 0.0, 10.0), None, None, lim, (0.0, 0.0), 0.05)
    round(b.alt, 1)   # 10.0
"""

import math
from dataclasses import dataclass

__all__ = ["Body", "Limits", "step", "HIT_SPEED", "offset_to_latlon", "latlon_to_offset", "wrap_360", "wrap_180", "G",
           "WIND_TAU"]

EARTH_RADIUS = 6378137.0
G = 9.80665
WIND_TAU = 3.0  # s: how fast the position controller learns a steady wind
DRAG = 0.12  # 1/s: speed-proportional lean that holds a constant cruise speed
HIT_SPEED = 0.5  # m/s across: meeting the ground faster than this is flying into it (ArduPilot lands slower)


def offset_to_latlon(lat0, lon0, north, east):
    """Small-offset (equirectangular) conversion, accurate to centimetres over a few kilometres."""
    lat = lat0 + math.degrees(north / EARTH_RADIUS)
    lon = lon0 + math.degrees(east / (EARTH_RADIUS * math.cos(math.radians(lat0))))
    return lat, lon


def latlon_to_offset(lat0, lon0, lat, lon):
    north = math.radians(lat - lat0) * EARTH_RADIUS
    east = math.radians(lon - lon0) * EARTH_RADIUS * math.cos(math.radians(lat0))
    return north, east


def wrap_360(deg):
    return deg % 360.0


def wrap_180(deg):
    d = (deg + 180.0) % 360.0 - 180.0
    return d


@dataclass
class Limits:
    """Controller limits in SI units (m/s, m/s/s, deg/s, deg)."""

    speed: float
    speed_up: float
    speed_dn: float
    accel: float
    accel_z: float
    yaw_rate: float
    angle_max: float


@dataclass
class Body:
    """Kinematic state: metres from home (north, east, up), ground velocity (m/s, z up), yaw (deg)."""

    n: float = 0.0
    e: float = 0.0
    alt: float = 0.0
    vn: float = 0.0
    ve: float = 0.0
    vz: float = 0.0
    cmd_vn: float = 0.0
    cmd_ve: float = 0.0
    yaw: float = 0.0
    yaw_speed: float = 0.0  # deg/s of the last step
    roll: float = 0.0  # rad
    pitch: float = 0.0  # rad
    wind_est_n: float = 0.0
    wind_est_e: float = 0.0
    on_ground: bool = True
    floor: float = 0.0  # the ground under the body, m above home (0: flat; flyaq.sitl.terrain over a model)
    hit: bool = False  # the last step flew into the ground (see step's floor_at)


def stop_speed(dist, accel, dt):
    """Fastest speed from which the vehicle, braking by ``accel * dt`` per step, stops within ``dist``.

    The discrete form of sqrt(2 a d): a continuous profile would overshoot by about v * dt at every arrival.
    """
    k = (-1.0 + math.sqrt(1.0 + 8.0 * dist / (accel * dt * dt))) / 2.0
    return accel * dt * k


def _approach(current, desired, max_delta):
    d = desired - current
    if d > max_delta:
        return current + max_delta
    if d < -max_delta:
        return current - max_delta
    return desired


def step(body, target, velocity, yaw_target, lim, wind, dt, yaw_dir=0, climb=None, floor_at=None):
    """Advance ``body`` by ``dt`` seconds.

    ``target`` is (north, east, alt) to fly to, or None; ``velocity`` (vn, ve, vup) is used when ``target`` is None
    (None for both means hold: brake to zero velocity); ``climb`` (m/s, up positive) overrides the vertical part of
    either (used to land at a fixed descent rate). ``yaw_target`` (deg) or None; ``yaw_dir`` forces the turn
    direction (1 clockwise, -1 counter-clockwise, 0 shortest). ``wind`` is (north, east) m/s the air moves.
    ``floor_at(north, east)`` (None: the ground stays at ``body.floor``) gives the ground under the new position;
    a body that ends the step below it while moving faster than :data:`HIT_SPEED` across has flown into the
    ground (``body.hit``); one that meets it more slowly (a landing, a creep up a slope) stands on it.
    """
    # --- horizontal: desired ground velocity
    if target is not None:
        dn, de = target[0] - body.n, target[1] - body.e
        dist = math.hypot(dn, de)
        if dist > 1e-6:
            speed = min(lim.speed, stop_speed(dist, lim.accel, dt), dist / dt)
            want_n, want_e = dn / dist * speed, de / dist * speed
        else:
            want_n = want_e = 0.0
    elif velocity is not None:
        want_n, want_e = velocity[0], velocity[1]
        s = math.hypot(want_n, want_e)
        if s > lim.speed:
            want_n, want_e = want_n * lim.speed / s, want_e * lim.speed / s
    else:
        want_n = want_e = 0.0
    if body.on_ground:
        want_n = want_e = 0.0
    # Limit the change of the commanded velocity vector by the horizontal acceleration.
    dvn, dve = want_n - body.cmd_vn, want_e - body.cmd_ve
    dv = math.hypot(dvn, dve)
    max_dv = lim.accel * dt
    if dv > max_dv:
        dvn, dve = dvn * max_dv / dv, dve * max_dv / dv
    acc_n, acc_e = dvn / dt, dve / dt
    body.cmd_vn += dvn
    body.cmd_ve += dve

    # --- vertical
    if climb is not None:
        want_z = max(-lim.speed_dn, min(lim.speed_up, climb))
    elif target is not None:
        dz = target[2] - body.alt
        lim_v = lim.speed_up if dz > 0 else lim.speed_dn
        want_z = math.copysign(min(lim_v, stop_speed(abs(dz), lim.accel_z, dt), abs(dz) / dt), dz)
    elif velocity is not None:
        want_z = max(-lim.speed_dn, min(lim.speed_up, velocity[2]))
    else:
        want_z = 0.0
    body.vz = _approach(body.vz, want_z, lim.accel_z * dt)

    # --- wind: the controller compensates what it has estimated; the rest moves the vehicle
    wn, we = wind
    if body.on_ground:
        body.wind_est_n = body.wind_est_e = 0.0
        err_n = err_e = 0.0
    else:
        k = min(1.0, dt / WIND_TAU)
        body.wind_est_n += (wn - body.wind_est_n) * k
        body.wind_est_e += (we - body.wind_est_e) * k
        err_n, err_e = wn - body.wind_est_n, we - body.wind_est_e
    body.vn = body.cmd_vn + err_n
    body.ve = body.cmd_ve + err_e
    body.n += body.vn * dt
    body.e += body.ve * dt
    body.alt += body.vz * dt
    if floor_at is not None:
        body.floor = floor_at(body.n, body.e)
        body.hit = body.alt < body.floor - 1e-6 and math.hypot(body.vn, body.ve) > HIT_SPEED
    if body.alt <= body.floor and (body.vz <= 0.0 or body.alt < body.floor):
        body.alt = body.floor
        body.vz = 0.0

    # --- yaw, rate limited
    if yaw_target is not None:
        diff = wrap_180(yaw_target - body.yaw)
        if yaw_dir > 0 and diff < 0 and abs(diff) > 1e-3:
            diff += 360.0
        elif yaw_dir < 0 and diff > 0 and abs(diff) > 1e-3:
            diff -= 360.0
        turn = _approach(0.0, diff, lim.yaw_rate * dt)
        body.yaw = wrap_360(body.yaw + turn)
        body.yaw_speed = turn / dt
    else:
        body.yaw_speed = 0.0

    # --- attitude from the horizontal force the rotors must produce (acceleration, drag, wind)
    if body.on_ground:
        body.roll = body.pitch = 0.0
        return
    fn = acc_n + DRAG * (body.cmd_vn - body.wind_est_n)
    fe = acc_e + DRAG * (body.cmd_ve - body.wind_est_e)
    y = math.radians(body.yaw)
    fwd = fn * math.cos(y) + fe * math.sin(y)
    right = -fn * math.sin(y) + fe * math.cos(y)
    amax = math.radians(lim.angle_max)
    body.pitch = max(-amax, min(amax, -math.atan2(fwd, G)))
    body.roll = max(-amax, min(amax, math.atan2(right, G)))
