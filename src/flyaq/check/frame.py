"""The checker's own local metric frame: an azimuthal equidistant projection centred on the mission.

Independent of :mod:`flyaq.geometry` on purpose: the checker must not share the generator's code path. Near the
centre (a few kilometres) distances are exact to well under a centimetre.

>>> f = Frame(13.4, 42.35)
>>> x, y = f.xy(13.4, 42.35)
>>> abs(x) < 1e-9 and abs(y) < 1e-9
True
"""

from __future__ import annotations

import numpy as np
from pyproj import CRS, Transformer

__all__ = ["Frame"]


class Frame:
    """WGS84 (lon, lat) <-> local metres (x east, y north); altitudes pass through unchanged."""

    def __init__(self, lon0: float, lat0: float):
        self.lon0, self.lat0 = float(lon0), float(lat0)
        local = CRS.from_proj4(f"+proj=aeqd +lat_0={self.lat0} +lon_0={self.lon0} +datum=WGS84 +units=m +no_defs")
        wgs = CRS.from_epsg(4326)
        self._fwd = Transformer.from_crs(wgs, local, always_xy=True)
        self._inv = Transformer.from_crs(local, wgs, always_xy=True)

    def __reduce__(self):  # pickled as its centre (pyproj's transformers are made again)
        return Frame, (self.lon0, self.lat0)

    @classmethod
    def centred_on(cls, lonlats) -> "Frame":
        a = np.asarray(list(lonlats), dtype=float).reshape(-1, 2)
        lo, hi = a.min(axis=0), a.max(axis=0)
        return cls((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0)

    def xy(self, lon, lat):
        x, y = self._fwd.transform(lon, lat)
        if np.ndim(x) == 0:
            return float(x), float(y)
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    def lonlat(self, x, y):
        lon, lat = self._inv.transform(x, y)
        if np.ndim(lon) == 0:
            return float(lon), float(lat)
        return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)

    def xyz(self, points) -> np.ndarray:
        """(n, 3) lon, lat, alt -> (n, 3) x, y, alt. Each distinct (lon, lat) is projected once (a plan's points
        repeat: every segment starts where the one before it ended), with the same result for each copy."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(p) == 0:
            return p.copy()
        if len(p) < 64:
            x, y = self._fwd.transform(p[:, 0], p[:, 1])
            return np.column_stack([np.asarray(x, float), np.asarray(y, float), p[:, 2]])
        lonlat, back = np.unique(p[:, :2], axis=0, return_inverse=True)
        x, y = self._fwd.transform(lonlat[:, 0], lonlat[:, 1])
        back = back.reshape(-1)
        return np.column_stack([np.asarray(x, float)[back], np.asarray(y, float)[back], p[:, 2]])
