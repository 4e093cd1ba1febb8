"""``flyaq check DIR --telemetry``: check what the drones actually flew against the mission and the plan.

Paper, section 5: the simulated missions' telemetry was analysed for no collision between drones, no violation of
no-fly zones and the like. Reads ``DIR/telemetry.csv`` (time, drone, latitude, longitude, altitude, heading,
groundspeed, mode, armed, battery) and ``DIR/events.csv`` (time, drone, kind, detail, latitude, longitude,
altitude; kinds photo, sent, received, state, failsafe), and reports:

* the minimum 3D distance of every pair of drones over the whole flight: both tracks are linearly interpolated on
  the union of their sample times, and in every interval the closest approach of the two linear motions is taken;
* every penetration of a no-fly zone or of an obstacle enlarged by the body size (maxSideLength) alone;
* every planned photo (a GoTo with an action in the QBL plan) without a photo event within ``photo_tol`` (3 m);
* every drone that does not end landed within ``home_tol`` (3 m) of home and disarmed; every failsafe event;
* the mission's duration.

>>> # run_telemetry_check(Workspace(), "public_event-plan")   # doctest: +SKIP
"""

from __future__ import annotations

import csv
import itertools
import math
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..errors import FlyaqError
from .obstacles import zone_hits
from .plan import load_plan
from .violations import Violation, format_position

__all__ = ["Track", "TelemetryResult", "read_telemetry", "read_events", "closest_approach", "check_telemetry",
           "run_telemetry_check"]

PHOTO_TOL = 3.0
HOME_TOL = 3.0
LANDED_ALT = 1.0
TOL = 1e-6


@dataclass
class Track:
    drone: str
    t: np.ndarray
    lonlatalt: np.ndarray  # (n, 3)
    armed: np.ndarray
    mode: list
    battery: np.ndarray


@dataclass
class TelemetryResult:
    violations: list
    duration: float
    min_pair: dict = field(default_factory=dict)  # (a, b) -> (distance, time)
    photos: tuple = (0, 0)  # (taken, planned)
    required: float = 0.0  # the separation the flight is held to (the mission's minimum unless overridden)


def _time(value, where):
    v = value.strip()
    try:
        return float(v)
    except ValueError:
        pass
    try:
        return datetime.fromisoformat(v.replace("Z", "+00:00")).timestamp()
    except ValueError:
        raise FlyaqError(f"{where}: '{v[:40]}' is not a time (seconds or ISO 8601)") from None


def _float(value, where, name):
    try:
        return float(value)
    except (TypeError, ValueError):
        raise FlyaqError(f"{where}: {name} '{str(value)[:40]}' is not a number") from None


def _bool(value):
    return str(value).strip().lower() in ("1", "true", "yes", "armed", "t")


def _rows(path, required):
    if not path.is_file():
        raise FlyaqError(f"{path}: no such file")
    with open(path, newline="", encoding="utf-8") as fh:
        # the lines above the header starting with '#' are the plan stamp (flyaq.planfolder.csv_stamp) and
        # comments; only those: inside the data a '#' line may continue a quoted field
        header, skipped = fh.readline(), 0
        while header.startswith("#"):
            header, skipped = fh.readline(), skipped + 1
        reader = csv.DictReader(itertools.chain([header], fh))
        missing = [c for c in required if c not in (reader.fieldnames or [])]
        if missing:
            raise FlyaqError(f"{path}: missing column(s) {', '.join(missing)}")
        for k, row in enumerate(reader, start=2 + skipped):
            yield f"{path.name} line {k}", row


def read_telemetry(path) -> dict:
    """drone -> Track, sorted by time."""
    cols = ("time", "drone", "latitude", "longitude", "altitude", "heading", "groundspeed", "mode", "armed",
            "battery")
    per = {}
    for where, row in _rows(Path(path), cols):
        per.setdefault(row["drone"], []).append((
            _time(row["time"], where), _float(row["longitude"], where, "longitude"),
            _float(row["latitude"], where, "latitude"), _float(row["altitude"], where, "altitude"),
            _bool(row["armed"]), row["mode"], _float(row["battery"] or "nan", where, "battery")))
    tracks = {}
    for d, rows in per.items():
        rows.sort(key=lambda r: r[0])
        a = np.array([r[:4] for r in rows], dtype=float)
        tracks[d] = Track(d, a[:, 0], a[:, 1:4], np.array([r[4] for r in rows]), [r[5] for r in rows],
                          np.array([r[6] for r in rows]))
    return tracks


def read_events(path) -> list[dict]:
    path = Path(path)
    if not path.is_file():
        return []
    out = []
    for where, row in _rows(path, ("time", "drone", "kind", "detail", "latitude", "longitude", "altitude")):
        ev = dict(row)
        ev["time"] = _time(row["time"], where)
        for k in ("latitude", "longitude", "altitude"):
            ev[k] = _float(row[k], where, k) if str(row[k]).strip() not in ("", "nan", "None") else None
        out.append(ev)
    return out


def closest_approach(t, pa, pb):
    """Smallest distance between two linearly moving points sampled at the common times t ((n,), (n, 3), (n, 3)):
    in each interval the relative position is linear, its minimum norm is found analytically. (distance, time)."""
    rel = pb - pa
    if len(t) == 1:
        return float(np.linalg.norm(rel[0])), float(t[0])
    r0, r1 = rel[:-1], rel[1:]
    d = r1 - r0
    dd = np.einsum("ij,ij->i", d, d)
    s = np.where(dd > 1e-18, -np.einsum("ij,ij->i", r0, d) / np.where(dd > 1e-18, dd, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    dist = np.linalg.norm(r0 + s[:, None] * d, axis=1)
    k = int(np.argmin(dist))
    return float(dist[k]), float(t[k] + s[k] * (t[k + 1] - t[k]))


def _interp(track, frame, t):
    xyz = frame.xyz(track.lonlatalt)
    return np.column_stack([np.interp(t, track.t, xyz[:, i]) for i in range(3)])


def check_telemetry(ws, folder, *, photo_tol=PHOTO_TOL, home_tol=HOME_TOL, separation=None) -> TelemetryResult:
    folder = Path(folder)
    plan = load_plan(ws, folder)
    tracks = read_telemetry(folder / "telemetry.csv")
    events = read_events(folder / "events.csv")
    frame = plan.frame
    sep = plan.min_separation if separation is None else float(separation)
    out = []
    known = {d.name for d in plan.drones}
    for d in sorted(set(tracks) - known):
        out.append(Violation("telemetry", d, None, None, "telemetry of a drone the mission does not have"))
    for d in plan.drones:
        if d.name not in tracks:
            out.append(Violation("telemetry", d.name, None, d.home, "no telemetry for this drone"))
    names = sorted(set(tracks) & known)
    # -- pairwise separation ----------------------------------------------------------------------------------
    min_pair = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ta, tb = tracks[a].t, tracks[b].t
            lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
            if lo > hi:
                continue
            t = np.union1d(ta[(ta >= lo) & (ta <= hi)], tb[(tb >= lo) & (tb <= hi)])
            t = np.union1d(t, [lo, hi])
            dist, when = closest_approach(t, _interp(tracks[a], frame, t), _interp(tracks[b], frame, t))
            min_pair[(a, b)] = (dist, when)
            if dist < sep - TOL:
                pa = _interp(tracks[a], frame, np.array([when]))[0]
                lon, lat = frame.lonlat(pa[0], pa[1])
                out.append(Violation("separation", a, None, (lon, lat, pa[2]),
                                     f"came {dist:.2f} m from {b} at t = {when - _t0(tracks):.1f} s "
                                     f"(minimum {sep:g} m)"))
    # -- no-fly zones and obstacles, enlarged by the body only ------------------------------------------------
    body = {d.name: d.body for d in plan.drones}
    for name in names:
        tr = tracks[name]
        if len(tr.t) < 2:
            continue
        xyz = frame.xyz(tr.lonlatalt)
        hits, _ = zone_hits(plan.zones, xyz[:-1], xyz[1:], np.full(len(xyz) - 1, body[name]))
        seen = set()
        for k, z, dist, (px, py, pz), r in hits:
            if z in seen:  # one line per zone and drone: the first entry
                continue
            seen.add(z)
            zone = plan.zones[z]
            lon, lat = frame.lonlat(px, py)
            n = sum(1 for h in hits if h[1] == z)
            out.append(Violation(zone.kind, name, None, (lon, lat, pz),
                                 f"flew into {'no-fly zone' if zone.kind == 'no-fly' else 'obstacle'} "
                                 f"'{zone.name}' (enlarged by {r:g} m) at t = {tr.t[k] - _t0(tracks):.1f} s, "
                                 f"{n} sample interval(s)"))
    # -- photos -------------------------------------------------------------------------------------------------
    seg = plan.segments
    taken = planned = 0
    for d in plan.drones:
        want = [k for k in range(len(seg)) if seg.drone[k] == plan.drone_index(d.name) and seg.kind[k] == "goto"
                and seg.action[k]]
        if not want:
            continue
        shots = [(e["longitude"], e["latitude"], e["altitude"]) for e in events
                 if e["drone"] == d.name and e["kind"] == "photo" and e["longitude"] is not None]
        tree = cKDTree(frame.xyz(shots)) if shots else None
        planned += len(want)
        for k in want:
            if tree is not None:
                dist, _ = tree.query(seg.p1[k], k=1)
            else:
                dist = math.inf
            if dist <= photo_tol:
                taken += 1
                continue
            far = "no photo at all" if not np.isfinite(dist) else f"nearest photo {dist:.1f} m away"
            out.append(Violation("photo", d.name, seg.target[k], tuple(seg.g1[k]),
                                 f"planned {seg.action[k]} not taken within {photo_tol:g} m ({far})"))
    # -- landing, disarming, failsafes -------------------------------------------------------------------------
    for d in plan.drones:
        tr = tracks.get(d.name)
        if tr is None:
            continue
        last = tr.lonlatalt[-1]
        x, y = frame.xy(last[0], last[1])
        off = math.hypot(x - d.home_xy[0], y - d.home_xy[1])
        if off > home_tol or last[2] > LANDED_ALT:
            out.append(Violation("landing", d.name, None, tuple(last),
                                 f"ends {off:.1f} m from home at {last[2]:.1f} m altitude (landed within "
                                 f"{home_tol:g} m expected)"))
        if tr.armed[-1]:
            out.append(Violation("landing", d.name, None, tuple(last), "still armed at the end of the telemetry"))
    for e in events:
        if e["kind"] == "failsafe":
            pos = (e["longitude"], e["latitude"], e["altitude"]) if e["longitude"] is not None else None
            out.append(Violation("failsafe", e["drone"], None, pos,
                                 f"failsafe at t = {e['time'] - _t0(tracks):.1f} s: {e['detail']}"))
    duration = (max(tr.t[-1] for tr in tracks.values()) - _t0(tracks)) if tracks else 0.0
    return TelemetryResult(out, float(duration), min_pair, (taken, planned), sep)


def _t0(tracks):
    return min(tr.t[0] for tr in tracks.values()) if tracks else 0.0


def run_telemetry_check(ws, folder, *, console=None, **kw) -> int:
    """Print the flight's pairwise distances and every violation; 1 on any violation, 0 otherwise."""
    from rich.console import Console
    from rich.table import Table

    console = console or Console(highlight=False, soft_wrap=True)
    res = check_telemetry(ws, folder, **kw)
    pairs = Table(title="closest approach of every pair of drones")
    for col in ("drones", "distance (m)", "at t (s)"):
        pairs.add_column(col)
    for (a, b), (dist, when) in sorted(res.min_pair.items(), key=lambda kv: kv[1][0]):
        pairs.add_row(f"{a} - {b}", f"{dist:.2f}", f"{when:.1f}")
    if res.min_pair:
        console.print(pairs)
    if res.violations:
        table = Table(title=f"{len(res.violations)} violation(s) in the flight")
        for col in ("kind", "drone", "state", "position", "what"):
            table.add_column(col, overflow="fold")
        for v in res.violations:
            table.add_row(v.kind, v.drone or "-", v.state or "-", format_position(v.position), v.message)
        console.print(table)
    closest = min((v[0] for v in res.min_pair.values()), default=None)
    summary = (f"duration {res.duration:.1f} s, photos {res.photos[0]}/{res.photos[1]}, "
               f"closest approach {closest:.2f} m (minimum {res.required:g} m)" if closest is not None else
               f"duration {res.duration:.1f} s, photos {res.photos[0]}/{res.photos[1]}")
    if res.violations:
        console.print(f"flight is NOT safe: {len(res.violations)} violation(s); {summary}")
        return 1
    console.print(f"flight is safe: {summary}")
    return 0
