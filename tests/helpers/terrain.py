"""The terrain tests' synthetic ground: an SRTM tile N42E013 (L'Aquila's) at BASE metres with a RELIEF-metre
Gaussian hill centred on HILL, and a one-drone survey over the hill's top (shared by tests/test_terrain*.py)."""

from __future__ import annotations

import numpy as np

from flyaq.terrain import hgt_bytes

from .missions import LAT0, LON0

__all__ = ["HILL", "BASE", "RELIEF", "SIGMA_M", "hill_heights", "write_hill", "hill_mission"]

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


def _reference(ws, name):
    return ws.models.mml.getEClassifier("AltitudeReference").getEEnumLiteral(name)


def hill_mission(ws, folder, reference="ground", altitude=25.0, grid=60.0, dem="N42E013.hgt"):
    """d1 at the origin surveys 180 x 160 m over the hill's top (BASE + ~20 m above its home's ground)."""
    from .missions import Builder

    b = Builder(ws, "hill")
    d1 = b.drone("d1", 0.0, 0.0)
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    task = b.task("survey", b.rect(60.0, 20.0, 240.0, 180.0, alt=altitude), b.sweep(grid), [d1], b.photo())
    if reference is not None:
        task.altitudeReference = _reference(ws, reference)
    b.mission.graph.tasks.insert(0, start)
    b.mission.graph.tasks.append(end)
    b.seq(start, task)
    b.seq(task, end)
    if dem is not None:
        b.mission.elevationModel = dem
    write_hill(folder)
    return b.save(folder / "hill.xmi")
