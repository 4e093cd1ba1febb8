"""``flyaq check DIR --telemetry``: check what the drones actually flew against the mission and the plan.

Paper, section 5: the simulated missions' telemetry was analysed for no collision between drones, no violation of
no-fly zones and the like. Reads ``DIR/telemetry.csv`` (time, drone, latitude, longitude, altitude, heading,
groundspeed, mode, armed, battery) and ``DIR/events.csv`` (time, drone, kind, detail, latitude, longitude,
altitude; kinds photo, sent, received, state, failsafe), and reports:

* the minimum 3D distance of every pair of drones over the whole flight: both tracks are linearly interpolated on
  the union of their sample times, and in every interval the closest approach of the two linear motions is taken;
* every penetration of a no-fly zone or of an obstacle enlarged by the body size (maxSideLength) alone;
* every planned photo (a GoTo with an action in the QBL plan) without a photo event within ``photo_tol`` (3 m),
  and every photo taken more than ``photo_bound`` (1 m, in 3D) from its planned point: a photo taken in flight
  (issue 16) lands where the drone was when the camera fired, not where the plan put it;
* the coverage of each photo task judged on the positions where the photos were actually taken (the vehicle's
  photo events, CAMERA_FEEDBACK on a real one) by the plan checker's own coverage rule
  (:func:`flyaq.check.coverage.check_coverage`: the camera footprint at each photo's position, or the grid cell a
  photo was taken in, :func:`judged_positions`); it must reach what the same rule gives the planned photo points,
  up to the 99.5 % the plan is held to;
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

import dataclasses

import numpy as np
from scipy.spatial import cKDTree

from ..errors import FlyaqError
from .coverage import AREA_FRACTION, check_coverage
from .obstacles import zone_hits
from .plan import Segments, load_plan
from .violations import Violation, format_position

__all__ = ["Track", "TelemetryResult", "read_telemetry", "read_events", "closest_approach", "check_telemetry",
           "photo_coverage", "judged_positions", "run_telemetry_check", "PHOTO_BOUND"]

PHOTO_TOL = 3.0
PHOTO_BOUND = 1.0  # m (3D): the farthest a photo may be taken from its planned point (issue 16: in simulation)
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
    photo_offsets: list = field(default_factory=list)  # m: each planned photo's distance to the photo taken for it
    coverage: dict = field(default_factory=dict)  # photo task -> (fraction from the photos taken, from the plan)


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


def _home_ground(plan, name) -> float:
    """The ground at drone ``name``'s home (m AMSL) over an elevation model, 0 over flat ground: what turns its
    recorded altitudes (above its home) into those of the zones' bands (:func:`flyaq.check.terrain.z_shift`)."""
    ground = getattr(plan, "home_ground", None)
    index = plan.drone_index(name)
    return 0.0 if ground is None or index is None else float(ground[index])


def _interp(track, frame, t):
    xyz = frame.xyz(track.lonlatalt)
    return np.column_stack([np.interp(t, track.t, xyz[:, i]) for i in range(3)])


def _photo_segments(seg, idx, xyz) -> Segments:
    """The photo GoTos ``idx`` of ``seg`` alone, each ending at ``xyz`` (where its photo was taken): what the
    coverage rule reads of a plan, so that it judges the photos taken instead of the waypoints planned."""
    pick = lambda values: [values[k] for k in idx]  # noqa: E731
    return Segments(drone=seg.drone[idx], p0=xyz, p1=xyz, g0=seg.g1[idx], g1=seg.g1[idx], kind=pick(seg.kind),
                    state=pick(seg.state), target=pick(seg.target), src_task=pick(seg.src_task),
                    dst_task=pick(seg.dst_task), src_phase=pick(seg.src_phase), exec_task=pick(seg.exec_task),
                    action=pick(seg.action))


def photo_coverage(plan, planned, idx, taken_xyz) -> dict:
    """task -> (covered fraction from the photos taken at ``taken_xyz`` for the photo GoTos ``idx``, covered
    fraction from the points of every planned photo GoTo ``planned``) for every task of those GoTos, by the plan
    checker's coverage rule on those points alone."""
    planned = np.asarray(planned, dtype=int)
    idx = np.asarray(idx, dtype=int)
    if not len(planned):
        return {}
    seg = plan.segments
    inputs = dict(plan.inputs)
    inputs["coverage"] = {"maps": None, "tasks": plan.inputs["coverage"]["tasks"]}
    fractions = []
    for which, xyz in ((idx, judged_positions(plan, idx, taken_xyz)), (planned, seg.p1[planned])):
        _, stats = check_coverage(dataclasses.replace(plan, segments=_photo_segments(seg, which, xyz),
                                                      inputs=inputs))
        fractions.append(stats["tasks"])
    tasks = {seg.src_task[k] for k in planned} | {seg.dst_task[k] for k in planned}
    return {t: (fractions[0].get(t, 0.0), fractions[1][t]) for t in sorted(tasks) if t in fractions[1]}


def judged_positions(plan, idx, taken_xyz) -> np.ndarray:
    """Where each photo GoTo of ``idx`` counts as taken for the coverage: a task in a camera's terms is judged by the
    footprint at the photo's actual position; a task given as a grid (cells of its grid size, the paper's sweep(d))
    credits the cell of a planned point whose photo was taken inside it (within half the grid of the point), and a
    photo taken outside its cell counts where it was taken."""
    seg = plan.segments
    taken = np.asarray(taken_xyz, dtype=float).reshape(-1, 3)
    grids = {name: d for name, _, d, _, _ in plan.inputs["coverage"]["tasks"] if type(d) is float}
    out = taken.copy()
    for n, k in enumerate(idx):
        d = grids.get(seg.dst_task[k], grids.get(seg.src_task[k]))
        if d is not None and np.linalg.norm(taken[n, :2] - seg.p1[k, :2]) <= d / 2.0:
            out[n] = seg.p1[k]
    return out


def check_telemetry(ws, folder, *, photo_tol=PHOTO_TOL, home_tol=HOME_TOL, separation=None,
                    photo_bound=PHOTO_BOUND) -> TelemetryResult:
    """What the drones flew against the plan in ``folder`` (see the module's list); ``photo_bound`` is the largest
    distance allowed between a photo and its planned point."""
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
            # over an elevation model each track's altitudes are above its own home: compared above sea level
            up_a, up_b = (np.array([0.0, 0.0, _home_ground(plan, n)]) for n in (a, b))
            dist, when = closest_approach(t, _interp(tracks[a], frame, t) + up_a, _interp(tracks[b], frame, t) + up_b)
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
        hits, _ = zone_hits(plan.zones, xyz[:-1], xyz[1:], np.full(len(xyz) - 1, body[name]),
                            z_shift=np.full(len(xyz) - 1, _home_ground(plan, name)))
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
    # -- photos, and the coverage they give ----------------------------------------------------------------------
    found, taken, planned, offsets, coverage = _photos(plan, events, photo_tol, photo_bound)
    out.extend(found)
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
    return TelemetryResult(out, float(duration), min_pair, (taken, planned), sep, offsets, coverage)


def _photos(plan, events, photo_tol, photo_bound):
    """(violations, photos taken, photos planned, each planned photo's distance to its photo, coverage by task):
    every planned photo (a GoTo with an action) matched with the nearest photo event of its drone in 3D."""
    frame, out = plan.frame, []
    seg = plan.segments
    taken = planned = 0
    offsets, matched, matched_xyz, wanted = [], [], [], []
    for d in plan.drones:
        want = [k for k in range(len(seg)) if seg.drone[k] == plan.drone_index(d.name) and seg.kind[k] == "goto"
                and seg.action[k]]
        if not want:
            continue
        wanted.extend(want)
        shots = [(e["longitude"], e["latitude"], e["altitude"]) for e in events
                 if e["drone"] == d.name and e["kind"] == "photo" and e["longitude"] is not None]
        tree = cKDTree(frame.xyz(shots)) if shots else None
        planned += len(want)
        for k in want:
            if tree is not None:
                dist, j = tree.query(seg.p1[k], k=1)
            else:
                dist = math.inf
            if dist <= photo_tol:
                taken += 1
                offsets.append(float(dist))
                matched.append(k)
                matched_xyz.append(tree.data[j])
                if dist > photo_bound:
                    out.append(Violation("photo", d.name, seg.target[k], tuple(seg.g1[k]),
                                         f"planned {seg.action[k]} taken {dist:.2f} m from its point (at most "
                                         f"{photo_bound:g} m)"))
                continue
            far = "no photo at all" if not np.isfinite(dist) else f"nearest photo {dist:.1f} m away"
            out.append(Violation("photo", d.name, seg.target[k], tuple(seg.g1[k]),
                                 f"planned {seg.action[k]} not taken within {photo_tol:g} m ({far})"))
    # the coverage from the photos taken
    coverage = photo_coverage(plan, wanted, matched, matched_xyz)
    for task, (got, claimed) in coverage.items():
        if got < min(claimed, AREA_FRACTION) - TOL:
            out.append(Violation("coverage", None, None, None,
                                 f"task {task}: the photo positions cover {100 * got:.2f} % (the planned photo points "
                                 f"{100 * claimed:.2f} %, at least {100 * min(claimed, AREA_FRACTION):g} % needed)"))
    return out, taken, planned, offsets, coverage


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
    if res.coverage:
        # (no "photos " in these words: the summary line's "photos N/M" is what readers look for)
        cov = Table(title="coverage judged on the photo positions")
        for col in ("task", "from the photo positions (%)", "from the planned points (%)"):
            cov.add_column(col)
        for task, (got, claimed) in res.coverage.items():
            cov.add_row(task, f"{100 * got:.2f}", f"{100 * claimed:.2f}")
        console.print(cov)
    if res.violations:
        table = Table(title=f"{len(res.violations)} violation(s) in the flight")
        for col in ("kind", "drone", "state", "position", "what"):
            table.add_column(col, overflow="fold")
        for v in res.violations:
            table.add_row(v.kind, v.drone or "-", v.state or "-", format_position(v.position), v.message)
        console.print(table)
    closest = min((v[0] for v in res.min_pair.values()), default=None)
    photos = f"photos {res.photos[0]}/{res.photos[1]}"
    if res.photo_offsets:
        photos += (f" (from their planned points: median {float(np.median(res.photo_offsets)):.2f} m, "
                   f"max {max(res.photo_offsets):.2f} m)")
    summary = (f"duration {res.duration:.1f} s, {photos}, "
               f"closest approach {closest:.2f} m (minimum {res.required:g} m)" if closest is not None else
               f"duration {res.duration:.1f} s, {photos}")
    if res.violations:
        console.print(f"flight is NOT safe: {len(res.violations)} violation(s); {summary}")
        return 1
    console.print(f"flight is safe: {summary}")
    return 0
