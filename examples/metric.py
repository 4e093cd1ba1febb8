"""Lay a mission out in metres: MML coordinates and polygons from x (east) and y (north) around an origin.

The examples' ``build_mission.py`` scripts use it so their distances (zones apart, homes apart) are exact::

    from flyaq.examples.metric import MetricLayout
    layout = MetricLayout(ws, lon0=13.39977, lat0=42.35055)
    square = layout.rect(-70, -40, 70, 40, alt=25.0)
"""

from pyproj import CRS, Transformer

__all__ = ["MetricLayout"]


class MetricLayout:
    """Azimuthal-equidistant metres around (lon0, lat0) -> MML elements of the workspace ``ws``."""

    def __init__(self, ws, lon0: float, lat0: float):
        self.mk = ws.models.create
        aeqd = CRS.from_proj4(f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m")
        self._to_wgs = Transformer.from_crs(aeqd, CRS.from_epsg(4326), always_xy=True)

    def coord(self, x, y, alt=0.0):
        lon, lat = self._to_wgs.transform(x, y)
        # 8 decimals: ~1 mm, and files that do not change with the last bits of the projection
        return self.mk("mml", "Coordinate", longitude=round(lon, 8), latitude=round(lat, 8), altitude=float(alt))

    def polygon(self, points, alt=0.0):
        return self.mk("mml", "Polygon", vertices=[self.coord(x, y, alt) for x, y in points])

    def rect(self, x0, y0, x1, y1, alt=0.0):
        return self.polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], alt)
