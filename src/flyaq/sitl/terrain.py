"""The ground under a simulated vehicle: where an elevation model says it is, instead of flat at home.

A vehicle's body coordinates are metres north, east and up from its EKF origin (its home, on the ground). Over an
elevation model (:class:`flyaq.terrain.ElevationModel`, the plan folder's ``terrain/`` copy that ``flyaq
simulate`` passes) the ground under the body is ``ground(lat, lon) - origin altitude``: the vehicle stands on it,
takes off from it, lands on it, and a flight below it is a crash (:mod:`flyaq.sitl.vehicle`).

The look-up runs once per physics step per vehicle, so it is plain scalar arithmetic on the model's grid (no
numpy call per step, which costs more than the rest of the step): the bilinear height of the cell under the point.
A point beyond the model's edge takes the height at the nearest edge (a vehicle that drifted off a map it was
planned inside of does not stop the simulator).

>>> import numpy as np
>>> from flyaq.terrain import ElevationModel
>>> dem = ElevationModel(np.array([[110.0, 110.0], [100.0, 100.0]]), west=13.0, south=42.0, east=13.01, north=42.01)
>>> g = Ground(dem, 42.0, 13.005, 100.0)
>>> round(g.floor(0.0, 0.0), 3), round(g.floor(555.0, 0.0), 2) > 4.9, round(g.amsl(42.01, 13.0), 3)
(0.0, True, 110.0)
"""

from __future__ import annotations

import math

from .physics import offset_to_latlon

__all__ = ["Ground"]


class Ground:
    """Ground heights of ``dem`` for a vehicle whose EKF origin is (``lat0``, ``lon0``, ``alt0`` m AMSL)."""

    def __init__(self, dem, lat0, lon0, alt0):
        self.dem = dem
        self.lat0, self.lon0, self.alt0 = float(lat0), float(lon0), float(alt0)
        self.rows, self.cols = dem.heights.shape
        self.h = dem.heights  # .item(i, j) reads one float without making a numpy scalar
        self.kr = (self.rows - 1) / (dem.north - dem.south)
        self.kc = (self.cols - 1) / (dem.east - dem.west)
        dlon, dlat = dem.spacing_deg()
        self.spacing_m = min(dlat * 111320.0, dlon * 111320.0 * math.cos(math.radians(self.lat0)))
        # the grid's row and column are linear in the body's north and east (offset_to_latlon's small-offset
        # conversion): two multiply-adds per look-up instead of the trigonometry of a conversion
        lat1, lon1 = offset_to_latlon(self.lat0, self.lon0, 1.0, 1.0)
        self.r0, self.dr = (dem.north - self.lat0) * self.kr, (lat1 - self.lat0) * self.kr
        self.c0, self.dc = (self.lon0 - dem.west) * self.kc, (lon1 - self.lon0) * self.kc
        self._cell = None  # the last cell looked up (see _coefficients)

    def amsl(self, lat, lon) -> float:
        """The bilinear ground height (m AMSL) at (``lat``, ``lon``), the nearest edge's beyond the model."""
        d = self.dem
        return self._at((d.north - lat) * self.kr, (lon - d.west) * self.kc)

    def _at(self, r, c) -> float:
        """The bilinear height at fractional row ``r``, column ``c`` of the grid (clamped to its edges)."""
        r = min(max(r, 0.0), self.rows - 1.0)
        c = min(max(c, 0.0), self.cols - 1.0)
        r0, c0 = min(int(r), self.rows - 2), min(int(c), self.cols - 2)
        fr, fc = r - r0, c - c0
        h = self.h.item
        top = h(r0, c0) * (1.0 - fc) + h(r0, c0 + 1) * fc
        bottom = h(r0 + 1, c0) * (1.0 - fc) + h(r0 + 1, c0 + 1) * fc
        return top * (1.0 - fr) + bottom * fr

    def floor(self, north, east) -> float:
        """The ground under body position (``north``, ``east``), in metres above the EKF origin."""
        r = min(max(self.r0 - north * self.dr, 0.0), self.rows - 1.0)
        c = min(max(self.c0 + east * self.dc, 0.0), self.cols - 1.0)
        cell = self._cell
        if cell is None or not (cell[0] <= r <= cell[0] + 1 and cell[1] <= c <= cell[1] + 1):
            cell = self._cell = self._coefficients(min(int(r), self.rows - 2), min(int(c), self.cols - 2))
        fr, fc = r - cell[0], c - cell[1]
        return cell[2] + cell[3] * fr + (cell[4] + cell[5] * fr) * fc - self.alt0

    def _coefficients(self, r0, c0) -> tuple:
        """The cell at row ``r0``, column ``c0`` as ``(r0, c0, a, b, k, m)``: its height at fractions (fr, fc) is
        ``a + b fr + (k + m fr) fc``. A vehicle stays in one cell for many steps, so its corners are read once."""
        h = self.h.item
        nw, ne, sw, se = h(r0, c0), h(r0, c0 + 1), h(r0 + 1, c0), h(r0 + 1, c0 + 1)
        return (r0, c0, nw, sw - nw, ne - nw, se - sw - ne + nw)
