"""Write dem.tif: a small synthetic elevation model of the hill L'Aquila's historic centre stands on.

This is NOT measured data. It is a smooth relief made up to resemble the town's site at the scale of the example:
the centre lies on a hill that rises towards the north-east (the Forte Spagnolo side, about 740 m) and falls to the
south-west towards the Aterno valley (about 650 m at the edge of the file); the model puts Piazza del Duomo
(42.3498 N, 13.3995 E) at about 714 m, the town's usual quoted elevation. The shape is a broad dome (sigma 700 m)
on a plane tilted down to the south-west, plus a shallow gully to the south of the square, so the survey's
terrain following has a slope and a bend to follow. Check real ground data (SRTM, the Regione Abruzzo DTM) before
flying anywhere.

The file is a GeoTIFF in EPSG:4326, north up, float32 heights in metres above mean sea level rounded to 0.1 m,
pixel centres on a 1/3 arc-second grid (about 10 m), deflate-compressed: flyaq reads it with rasterio
(``pip install 'flyaq[terrain]'``). Run: ``python examples/laquila/make_dem.py`` (writes dem.tif beside this file;
the output is the same bytes every time).
"""

from pathlib import Path

import numpy as np

__all__ = ["WEST", "SOUTH", "EAST", "NORTH", "STEP", "relief", "grid", "write"]

#: the extent of the pixel centres, degrees (about 1.3 km x 1.4 km around the square)
WEST, SOUTH, EAST, NORTH = 13.3915, 42.3435, 13.4075, 42.3565
#: 1/3 arc-second between pixel centres
STEP = 1.0 / 10800.0
_CREST = (13.4035, 42.3530)  # top of the dome, north-east of the square
_GULLY = (13.3995, 42.3489)  # the low ground along the south side of the square
_M_LON, _M_LAT = 82_300.0, 111_050.0  # metres per degree at 42.35 N


def relief(lon, lat):
    """Synthetic ground height (m AMSL) at ``lon``, ``lat`` (degrees, numpy arrays)."""
    dx, dy = (lon - _CREST[0]) * _M_LON, (lat - _CREST[1]) * _M_LAT
    dome = 80.0 * np.exp(-(dx * dx + dy * dy) / (2.0 * 700.0 ** 2))
    tilt = 0.012 * (dx + dy) / np.sqrt(2.0)  # down to the south-west
    gx, gy = (lon - _GULLY[0]) * _M_LON, (lat - _GULLY[1]) * _M_LAT
    gully = -6.0 * np.exp(-(gx * gx) / (2.0 * 120.0 ** 2) - (gy * gy) / (2.0 * 60.0 ** 2))
    return 658.4 + dome + tilt + gully


def grid():
    """``(heights, transform_coefficients)``: row 0 north; the affine (a, b, c, d, e, f) of the pixel corners."""
    cols = int(round((EAST - WEST) / STEP)) + 1
    rows = int(round((NORTH - SOUTH) / STEP)) + 1
    lon = WEST + STEP * np.arange(cols)
    lat = NORTH - STEP * np.arange(rows)
    heights = np.round(relief(lon[None, :], lat[:, None]), 1).astype("float32")
    return heights, (STEP, 0.0, WEST - STEP / 2, 0.0, -STEP, NORTH + STEP / 2)


def write(path):
    """Write the GeoTIFF to ``path`` (rasterio needed: the terrain extra)."""
    import rasterio

    heights, (a, b, c, d, e, f) = grid()
    rows, cols = heights.shape
    profile = dict(driver="GTiff", width=cols, height=rows, count=1, dtype="float32", crs="EPSG:4326",
                   transform=rasterio.Affine(a, b, c, d, e, f), nodata=-9999.0, compress="deflate", predictor=3)
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(heights, 1)
    return path


if __name__ == "__main__":
    out = write(Path(__file__).with_name("dem.tif"))
    h, _ = grid()
    print(f"wrote {out}: {h.shape[1]} x {h.shape[0]} samples, {h.min():.1f}-{h.max():.1f} m, "
          f"{out.stat().st_size} bytes")
