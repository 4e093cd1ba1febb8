"""flyaq check --telemetry: synthetic flights written as telemetry.csv / events.csv beside a hand-built plan."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from flyaq.check.telemetry import check_telemetry, closest_approach, run_telemetry_check
from flyaq.workspace import Workspace
from helpers.plans import LAWN_A, LAWN_B, two_tasks, wgs

T_COLS = ["time", "drone", "latitude", "longitude", "altitude", "heading", "groundspeed", "mode", "armed", "battery"]
E_COLS = ["time", "drone", "kind", "detail", "latitude", "longitude", "altitude"]


def _path(home, lawn, z=20.0):
    return [(*home, 0.0), (*home, z)] + [(x, y, z) for x, y in lawn] + [(*home, z), (*home, 0.0)]


def fly(waypoints, speed=5.0, dt=1.0, t0=0.0):
    """(t, x, y, z) samples every dt seconds along straight legs at ``speed``; the waypoints' arrival times."""
    pts = np.array(waypoints, dtype=float)
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arrive = t0 + np.concatenate([[0.0], np.cumsum(legs / speed)])
    t = np.arange(t0, arrive[-1] + dt, dt)
    t[-1] = min(t[-1], arrive[-1])
    xyz = np.column_stack([np.interp(t, arrive, pts[:, k]) for k in range(3)])
    return t, xyz, arrive


def write_flight(folder, flights, photos, extra_events=(), end_armed=()):
    """flights: drone -> (t, xyz); photos: drone -> [(t, x, y, z)]."""
    with open(folder / "telemetry.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(T_COLS)
        for d, (t, xyz) in flights.items():
            for k, (ti, (x, y, z)) in enumerate(zip(t, xyz)):
                lon, lat = wgs(x, y)
                armed = 1 if (k < len(t) - 1 or d in end_armed) else 0
                w.writerow([f"{ti:.3f}", d, lat, lon, z, 0, 5, "GUIDED", armed, 90])
    with open(folder / "events.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(E_COLS)
        for d, shots in photos.items():
            for ti, x, y, z in shots:
                lon, lat = wgs(x, y)
                w.writerow([f"{ti:.3f}", d, "photo", "TakePhoto", lat, lon, z])
        for row in extra_events:
            w.writerow(row)


def scenario(tmp_path, name="f"):
    sc = two_tasks(Workspace())
    sc.standard("d1", (0, 0), "A", LAWN_A)
    sc.standard("d2", (0, 60), "B", LAWN_B)
    return sc, sc.save(tmp_path / name)


def nominal(folder, *, skip_photo=None, detour=None, end_high=False, end_armed=()):
    flights, photos = {}, {}
    for d, home, lawn in (("d1", (0, 0), LAWN_A), ("d2", (0, 60), LAWN_B)):
        wps = _path(home, lawn)
        if detour and d == detour[0]:
            wps.insert(2, detour[1])
        if end_high and d == "d1":
            wps = wps[:-1]
        t, xyz, arrive = fly(wps)
        flights[d] = (t, xyz)
        base = 3 if detour and d == detour[0] else 2
        # photos at the cover points after the first (the first one is where the drone hovers)
        photos[d] = [(arrive[base + k], *wps[base + k]) for k in range(1, len(lawn))
                     if not (skip_photo and skip_photo == (d, k))]
    write_flight(folder, flights, photos, end_armed=end_armed)


def test_clean_flight(tmp_path, capsys):
    _, folder = scenario(tmp_path)
    nominal(folder)
    res = check_telemetry(Workspace(), folder)
    assert res.violations == [] and res.photos == (6, 6)
    assert res.duration > 10 and res.min_pair[("d1", "d2")][0] > 30
    assert run_telemetry_check(Workspace(), folder) == 0
    assert "flight is safe" in capsys.readouterr().out


def test_closest_approach_between_samples():
    # crossing at the origin half-way between two samples that are both 14 m apart
    t = np.array([0.0, 1.0])
    a = np.array([[-10.0, 0, 20], [10.0, 0, 20]])
    b = np.array([[0.0, -10, 20], [0.0, 10, 20]])
    dist, when = closest_approach(t, a, b)
    assert dist == pytest.approx(0.0, abs=1e-9) and when == pytest.approx(0.5)
    assert np.linalg.norm(a - b, axis=1).min() > 14


def test_crossing_between_samples_is_a_violation(tmp_path):
    _, folder = scenario(tmp_path)
    flights = {"d1": (np.array([0.0, 10.0]), np.array([[100.0, 100, 30], [200.0, 200, 30]])),
               "d2": (np.array([0.0, 10.0]), np.array([[100.0, 200, 30], [200.0, 100, 30]]))}
    write_flight(folder, flights, {})
    vs = [v for v in check_telemetry(Workspace(), folder).violations if v.kind == "separation"]
    assert len(vs) == 1 and "came 0.00 m from d2 at t = 5.0 s" in vs[0].message


def test_no_fly_penetration(tmp_path):
    sc = two_tasks(Workspace())
    sc.nofly("NF1", 10, -30, 20, -20)
    sc.standard("d1", (0, 0), "A", LAWN_A)
    sc.standard("d2", (0, 60), "B", LAWN_B)
    folder = sc.save(tmp_path / "nf")
    nominal(folder, detour=("d1", (15, -25, 20.0)))  # the flown path strays through NF1
    res = check_telemetry(Workspace(), folder)
    nf = [v for v in res.violations if v.kind == "no-fly"]
    assert len(nf) == 1 and nf[0].drone == "d1" and "NF1" in nf[0].message
    assert [v for v in res.violations if v.kind != "no-fly"] == []


def test_missed_photo_not_landed_and_armed(tmp_path, capsys):
    _, folder = scenario(tmp_path)
    nominal(folder, skip_photo=("d2", 2), end_high=True, end_armed=("d1",))
    res = check_telemetry(Workspace(), folder)
    ph = [v for v in res.violations if v.kind == "photo"]
    assert len(ph) == 1 and ph[0].drone == "d2" and "nearest photo" in ph[0].message
    land = [v.message for v in res.violations if v.kind == "landing"]
    assert any("20.0 m altitude" in m for m in land) and any("still armed" in m for m in land)
    assert run_telemetry_check(Workspace(), folder) == 1
    assert "flight is NOT safe" in capsys.readouterr().out
