"""Terrain (issue 16, item 3): elevation models read from SRTM .hgt tiles (and GeoTIFF with rasterio), ground
heights under WGS84 points, untrusted DEM files refused in one line. The DEM is synthetic, written by the tests: a
1201 x 1201 tile N42E013 (L'Aquila's) at 700 m with a 30 m hill centred on HILL.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from flyaq.errors import FlyaqError
from flyaq.terrain import HGT_VOID, ElevationModel, hgt_bytes, load_dem, read_hgt

from helpers.missions import LAT0, LON0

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


def test_hgt_tile_gives_its_samples_and_bilinear_heights_between(tmp_path):
    heights = np.round(hill_heights())
    dem = read_hgt(write_hill(tmp_path))
    assert dem.extent == (13.0, 42.0, 14.0, 43.0)
    # at the nodes, the samples themselves (row 0 is the northern edge, column 0 the western)
    step = 1.0 / 1200
    i, j = 780, 480
    assert float(dem.ground([13.0 + j * step], [43.0 - i * step])[0]) == pytest.approx(heights[i, j], abs=1e-6)
    assert float(dem.ground([13.0], [43.0])[0]) == heights[0, 0]
    # halfway between four nodes: their mean (bilinear)
    mid = dem.ground(np.array([13.0 + (j + 0.5) * step]), np.array([43.0 - (i + 0.5) * step]))
    assert mid[0] == pytest.approx(heights[i:i + 2, j:j + 2].mean())
    # vectorised: the hill's top is about 30 m above the plain 1 km away, shape kept
    top, plain = dem.ground(np.array([[HILL[0], HILL[0] + 0.0125]]), np.array([[HILL[1], HILL[1]]]))[0]
    assert top - plain == pytest.approx(RELIEF, abs=3.0)


def test_point_outside_the_model_is_an_error_naming_it(tmp_path):
    dem = read_hgt(write_hill(tmp_path))
    with pytest.raises(FlyaqError, match=r"N42E013.hgt.*\(lon 14\.500000, lat 42\.300000\) is outside its extent"):
        dem.ground([13.5, 14.5], [42.5, 42.3])


@pytest.mark.parametrize("name, data, message", [
    ("N42E013.hgt", b"\0" * 1000, "1000 bytes is not an SRTM tile"),
    ("hill.hgt", b"\0" * (2 * 1201 * 1201), "must be named after its south-west corner"),
    ("N95E013.hgt", b"\0" * (2 * 1201 * 1201), "no such tile"),
    ("N42E013.dem", b"", "unknown format"),
])
def test_malformed_dem_files_are_refused_in_one_line(tmp_path, name, data, message):
    (tmp_path / name).write_bytes(data)
    with pytest.raises(FlyaqError, match=message) as info:
        load_dem(tmp_path / name)
    assert "\n" not in str(info.value)


def test_voids_and_implausible_heights_are_refused_naming_their_position(tmp_path):
    heights = hill_heights()
    heights[600, 300] = HGT_VOID
    with pytest.raises(FlyaqError, match=r"a void at \(lon 13\.250000, lat 42\.500000\)"):
        read_hgt(write_hill(tmp_path, heights=heights))
    heights[600, 300] = 20000
    with pytest.raises(FlyaqError, match=r"height 20000 m at \(lon 13\.250000"):
        read_hgt(write_hill(tmp_path, heights=heights))


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(FlyaqError, match="N42E013.hgt': cannot read it"):
        read_hgt(tmp_path / "N42E013.hgt")


def test_geotiff_without_rasterio_asks_for_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rasterio", None)  # an import of it fails as when it is not installed
    (tmp_path / "dem.tif").write_bytes(b"II*\0")
    with pytest.raises(FlyaqError, match=r"needs rasterio: pip install 'flyaq\[terrain\]'"):
        load_dem(tmp_path / "dem.tif")


def test_geotiff_reads_the_same_ground_as_the_tile(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    heights = np.round(hill_heights())[700:900, 400:600].astype("float32")  # the hill's neighbourhood
    step = 1.0 / 1200
    west, north = 13.0 + 400 * step, 43.0 - 700 * step  # the first pixel's centre is that node
    transform = rasterio.Affine(step, 0.0, west - step / 2, 0.0, -step, north + step / 2)
    with rasterio.open(tmp_path / "hill.tif", "w", driver="GTiff", width=200, height=200, count=1,
                       dtype="float32", crs="EPSG:4326", transform=transform, nodata=-9999.0) as dst:
        dst.write(heights, 1)
    tif, tile = load_dem(tmp_path / "hill.tif"), read_hgt(write_hill(tmp_path))
    lon = np.linspace(HILL[0] - 0.01, HILL[0] + 0.01, 57)
    lat = np.linspace(HILL[1] - 0.008, HILL[1] + 0.01, 57)
    np.testing.assert_allclose(tif.ground(lon, lat), tile.ground(lon, lat), atol=1e-6)
    heights[5, 7] = -9999.0
    with rasterio.open(tmp_path / "void.tif", "w", driver="GTiff", width=200, height=200, count=1,
                       dtype="float32", crs="EPSG:4326", transform=transform, nodata=-9999.0) as dst:
        dst.write(heights, 1)
    with pytest.raises(FlyaqError, match="void.tif': a void at"):
        load_dem(tmp_path / "void.tif")


def test_elevation_model_in_memory_checks_its_grid():
    with pytest.raises(FlyaqError, match="at least 2 x 2"):
        ElevationModel(np.zeros((1, 5)), 13.0, 42.0, 13.1, 42.1)
