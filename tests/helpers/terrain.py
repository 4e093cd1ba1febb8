"""The terrain tests' synthetic ground: an SRTM tile N42E013 (L'Aquila's) at BASE metres with a RELIEF-metre
Gaussian hill centred on HILL, and a one-drone survey over the hill's top (shared by tests/test_terrain*.py)."""

from __future__ import annotations

import numpy as np

from flyaq.terrain import hgt_bytes

from .missions import LAT0, LON0

__all__ = ["HILL", "BASE", "RELIEF", "SIGMA_M", "hill_heights", "write_hill", "hill_mission", "altitude_reference",
           "alone_over_the_hill", "checked_qbl_text", "planned_over_the_hill"]

#: the hill's top (lon, lat): 150 m east, 100 m north of the tests' mission origin
HILL = (LON0 + 150.0 / (111320.0 * np.cos(np.radians(LAT0))), LAT0 + 100.0 / 110574.0)
BASE, RELIEF, SIGMA_M = 700.0, 30.0, 120.0


def hill_heights(n=1201, west=13.0, south=42.0):
    """The synthetic tile's heights (row 0 north): BASE plus a Gaussian hill of RELIEF metres, SIGMA_M wide."""
    lat = south + 1.0 - np.arange(n) / (n - 1)
    lon = west + np.arange(n) / (n - 1)
    dx = (lon[None, :] - HILL[0]) * 111320.0 * np.cos(np.radians(LAT0))
    dy = (lat[:, None] - HILL[1]) * 110574.0
    return BASE + RELIEF * np.exp(-(dx ** 2 + dy ** 2) / (2.0 * SIGMA_M ** 2))


def write_hill(folder, name="N42E013.hgt", heights=None):
    path = folder / name
    path.write_bytes(hgt_bytes(hill_heights() if heights is None else heights))
    return path


def altitude_reference(ws, name):
    """The AltitudeReference literal ``name`` (takeoff, ground, amsl)."""
    return ws.models.mml.getEClassifier("AltitudeReference").getEEnumLiteral(name)


def alone_over_the_hill(b, task, folder, name, dem="N42E013.hgt"):
    """Put ``task`` alone between a start and an end, name the elevation model ``dem`` (None: none), write the
    hill's tile into ``folder`` and save the mission there as ``name``."""
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.insert(0, start)
    b.mission.graph.tasks.append(end)
    b.seq(start, task)
    b.seq(task, end)
    if dem is not None:
        b.mission.elevationModel = dem
    write_hill(folder)
    return b.save(folder / name)


def checked_qbl_text(mission, folder):
    """``flyaq transform --no-scripts`` into ``folder/plan``, which ``flyaq check`` passes; the QBL model's text."""
    from .cli import run_cli

    r = run_cli("transform", mission, "-o", folder / "plan", "--no-scripts")
    assert r.returncode == 0, r.stderr
    assert run_cli("check", folder / "plan").returncode == 0
    return (folder / "plan" / "mission.qbl.xmi").read_text()


def planned_over_the_hill(ws, mission, folder):
    """The mission planned in memory into ``folder/plan``: (result, the hill's model, the plan's frame, d1's plan,
    the ground's height under d1's home)."""
    from flyaq.terrain import read_hgt
    from flyaq.transform import transform

    result = transform(ws, mission, folder / "plan", scripts=False)
    dem, frame = read_hgt(folder / "N42E013.hgt"), result.plan.frame
    dp = result.plan.drones["d1"]
    return result, dem, frame, dp, float(dem.ground(*frame.to_wgs84(dp.home[0], dp.home[1])))


def hill_mission(ws, folder, reference="ground", altitude=25.0, grid=60.0, dem="N42E013.hgt"):
    """d1 at the origin surveys 180 x 160 m over the hill's top (BASE + ~20 m above its home's ground)."""
    from .missions import Builder

    b = Builder(ws, "hill")
    d1 = b.drone("d1", 0.0, 0.0)
    task = b.task("survey", b.rect(60.0, 20.0, 240.0, 180.0, alt=altitude), b.sweep(grid), [d1], b.photo())
    if reference is not None:
        task.altitudeReference = altitude_reference(ws, reference)
    return alone_over_the_hill(b, task, folder, "hill.xmi", dem)
