import numpy as np
import pytest

from flyaq.geometry.frames import LocalFrame


def test_round_trip_within_30km_below_1cm():
    f = LocalFrame(11.3, 45.1)
    rng = np.random.default_rng(0)
    x = rng.uniform(-15000, 15000, 2000)
    y = rng.uniform(-15000, 15000, 2000)
    lon, lat = f.to_wgs84(x, y)
    x2, y2 = f.to_local(lon, lat)
    assert np.max(np.hypot(x2 - x, y2 - y)) < 0.01
    lon2, lat2 = f.to_wgs84(*f.to_local(lon, lat))
    assert np.max(np.abs(lon2 - lon)) < 1e-9 and np.max(np.abs(lat2 - lat)) < 1e-9


def test_scalars_and_centre_and_distances():
    f = LocalFrame(-122.0, 37.0)
    assert f.to_local(-122.0, 37.0) == pytest.approx((0.0, 0.0), abs=1e-9)
    x, y = f.to_local(-122.0, 37.1)
    assert isinstance(x, float) and x == pytest.approx(0.0, abs=1e-6)
    assert 11090 < y < 11110  # 0.1 degree of latitude is about 11.1 km
    lon, lat = f.to_wgs84(x, y)
    assert (lon, lat) == pytest.approx((-122.0, 37.1), abs=1e-12)


def test_around_uses_bbox_centre():
    f = LocalFrame.around([(10.0, 40.0), (10.2, 40.4), (10.1, 40.1)])
    assert (f.lon0, f.lat0) == pytest.approx((10.1, 40.2))
    with pytest.raises(ValueError):
        LocalFrame.around([])
    with pytest.raises(ValueError):
        LocalFrame(200.0, 0.0)
