"""Local metric frame around a mission: azimuthal equidistant projection centred on the mission (pyproj).

All geometry in :mod:`flyaq.geometry` works in metres (x east, y north). The projection is exact in distance and
azimuth from the centre and distorts less than 1e-6 relative within 30 km, far below GPS accuracy; the round trip
WGS84 -> local -> WGS84 is numerically exact (well under a centimetre).

Example::

    >>> f = LocalFrame(11.0, 45.0)
    >>> x, y = f.to_local(11.001, 45.0)
    >>> round(float(x), 1), round(float(y), 1)
    (78.8, 0.0)
"""

from __future__ import annotations

import numpy as np
from pyproj import CRS, Transformer

__all__ = ["LocalFrame"]


class LocalFrame:
    """Azimuthal equidistant frame centred on ``(lon0, lat0)`` (degrees, WGS84)."""

    def __init__(self, lon0: float, lat0: float):
        if not (-180.0 <= lon0 <= 180.0 and -90.0 <= lat0 <= 90.0):
            raise ValueError(f"frame centre ({lon0}, {lat0}) is not a WGS84 longitude/latitude")
        self.lon0 = float(lon0)
        self.lat0 = float(lat0)
        local = CRS.from_proj4(f"+proj=aeqd +lat_0={self.lat0} +lon_0={self.lon0} +x_0=0 +y_0=0 +datum=WGS84 +units=m")
        # always_xy: (lon, lat) order both ways, whatever the CRS axis order says. Transformer.from_crs(EPSG:4326,
        # local) searches the PROJ database for operations (~40 ms per frame) and picks the projection's own
        # pipeline (degrees -> radians, aeqd), which the CRS hands out directly: build both directions from it
        # (bit-identical results), and fall back to the search for a PROJ that words the pipeline otherwise.
        fwd = local.coordinate_operation.to_proj4()
        head = "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=aeqd "
        if fwd.startswith(head) and "+step" not in fwd[len(head):]:
            aeqd = fwd[len(head) - len("+proj=aeqd "):]
            self._fwd = Transformer.from_pipeline(fwd)
            self._inv = Transformer.from_pipeline(f"+proj=pipeline +step +inv {aeqd} +step +proj=unitconvert "
                                                  f"+xy_in=rad +xy_out=deg")
        else:  # pragma: no cover - other PROJ versions
            wgs84 = CRS.from_epsg(4326)
            self._fwd = Transformer.from_crs(wgs84, local, always_xy=True)
            self._inv = Transformer.from_crs(local, wgs84, always_xy=True)

    @classmethod
    def around(cls, lonlats) -> "LocalFrame":
        """A frame centred on the centre of the bounding box of ``lonlats`` (an (n, 2) array-like of lon, lat)."""
        a = np.asarray(lonlats, dtype=float).reshape(-1, 2)
        if len(a) == 0:
            raise ValueError("LocalFrame.around needs at least one (lon, lat)")
        lo, hi = a.min(axis=0), a.max(axis=0)
        return cls((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0)

    @staticmethod
    def _out(a, b, scalar):
        if scalar:
            return float(a), float(b)
        return np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def to_local(self, lon, lat):
        """WGS84 degrees -> local metres (x east, y north); scalars or arrays."""
        scalar = np.ndim(lon) == 0 and np.ndim(lat) == 0
        x, y = self._fwd.transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        return self._out(x, y, scalar)

    def to_wgs84(self, x, y):
        """Local metres -> WGS84 degrees (lon, lat); scalars or arrays."""
        scalar = np.ndim(x) == 0 and np.ndim(y) == 0
        lon, lat = self._inv.transform(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return self._out(lon, lat, scalar)

    def __repr__(self):
        return f"LocalFrame({self.lon0!r}, {self.lat0!r})"
