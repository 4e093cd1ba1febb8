"""Resource limits: a plan too big for the machine and a context of too many zones are refused up front, in one
line that gives the numbers and the way to raise the limit; nothing is written."""

import pytest

from helpers import EXAMPLES
from helpers.cli import run_cli
from flyaq.errors import FlyaqError
from flyaq.limits import Limits, check_limits, estimated_bytes, using_limits
from flyaq.resources import MAX_CONTEXT_ZONES
from flyaq.transform import transform
from helpers.missions import Builder

PUBLIC_EVENT = EXAMPLES / "public_event" / "mission.xmi"


def test_a_100_km2_zone_at_1_m_is_refused_before_planning(ws, tmp_path):
    b = Builder(ws, "huge")
    d1 = b.drone("d1", -5100, 0)
    b.task("field", b.rect(-5000, -5000, 5000, 5000, 30), b.sweep(1.0), [d1], b.photo())
    mission = b.save(tmp_path / "huge.xmi")
    assert run_cli("validate", mission).returncode == 0  # a valid mission: only its plan is too big
    r = run_cli("transform", mission, "-o", tmp_path / "plan")
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    line = lines[0]
    assert line.startswith("error: the plan would have about 100,000,000 waypoints (task 'field' 100,000,000), "
                           f"about {estimated_bytes(1e8) / 2 ** 30:,.1f} GiB of memory"), line
    assert "more than the limit of 2,000,000 waypoints" in line and "--max-waypoints N" in line, line
    assert not (tmp_path / "plan").exists()


def test_max_waypoints_option_lowers_and_raises_the_limit(tmp_path):
    r = run_cli("transform", PUBLIC_EVENT, "-o", tmp_path / "low", "--no-scripts", "--max-waypoints", "100")
    assert r.returncode == 2 and "more than the limit of 100 waypoints" in r.stderr, r.stderr
    assert "task 'PGT'" in r.stderr and not (tmp_path / "low").exists()
    r = run_cli("transform", PUBLIC_EVENT, "-o", tmp_path / "ok", "--no-scripts", "--max-waypoints", "1000")
    assert r.returncode == 0, r.stderr
    assert run_cli("check", tmp_path / "ok").returncode == 0


def test_the_memory_estimate_is_a_limit_of_its_own(ws, tmp_path):
    with pytest.raises(FlyaqError, match=r"about 0\.1 GiB of memory: more than the memory limit of 0\.0625 GiB"):
        check_limits({"PGT": 1000.0}, Limits(max_waypoints=10 ** 9, max_memory=2 ** 26))
    with using_limits(Limits(max_waypoints=10)), pytest.raises(FlyaqError, match="limit of 10 waypoints"):
        transform(ws, PUBLIC_EVENT, tmp_path / "plan", scripts=False)
    assert not (tmp_path / "plan").exists()


def test_a_context_of_too_many_zones_is_refused_before_loading(tmp_path):
    text = PUBLIC_EVENT.read_text()
    zone = ('<noFlyZones name="F{i}"><base><vertices longitude="13.6" latitude="42.2"/><vertices longitude="13.61" '
            'latitude="42.2"/><vertices longitude="13.6" latitude="42.21"/></base></noFlyZones>')
    at = text.index("    <noFlyZones")
    extra = MAX_CONTEXT_ZONES - 2  # the example has NF1, NF2 and one obstacle: one zone over the limit
    path = tmp_path / "many.xmi"
    path.write_text(text[:at] + "\n".join(zone.format(i=i) for i in range(extra)) + "\n" + text[at:])
    r = run_cli("validate", path)
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.strip() == (f"error: {path}: line 16: <context> holds {MAX_CONTEXT_ZONES + 1:,} no-fly zones "
                                f"and obstacles, more than the limit of {MAX_CONTEXT_ZONES:,}"), r.stderr


# -- sizes of a mission: costs that grow faster than the file are bounded by validation rules ---------------------

def _coords(b, xs, ys, alt):
    """Coordinates at local metres (xs, ys) around the Builder's origin, projected in one call."""
    import numpy as np

    from helpers.missions import _to_wgs

    lons, lats = _to_wgs.transform(np.asarray(xs, float), np.asarray(ys, float))
    return [b.mk("mml", "Coordinate", longitude=lon, latitude=lat, altitude=float(alt))
            for lon, lat in zip(lons.tolist(), lats.tolist())]


def _circle(b, n, radius, x0=0.0, y0=0.0, alt=30.0):
    import numpy as np

    t = np.arange(n) * (2 * np.pi / n)
    return b.mk("mml", "Polygon", vertices=_coords(b, x0 + radius * np.cos(t), y0 + radius * np.sin(t), alt))


def test_a_stray_latitude_is_named_instead_of_planned(tmp_path):
    # seed 11 #42 of the fuzzer: one road point at latitude 1e-300 made a 4,690 km road of 23,456 photos
    text = PUBLIC_EVENT.read_text().replace('latitude="42.34910956"', 'latitude="1e-300"', 1)
    assert 'latitude="1e-300"' in text
    path = tmp_path / "stray.xmi"
    path.write_text(text)
    for cmd in (("validate", path), ("transform", path, "-o", tmp_path / "plan")):
        r = run_cli(*cmd)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        errors = [line for line in r.stderr.splitlines() if line.startswith("error: ")]
        assert len(errors) == 1, r.stderr
        assert errors[0].startswith("error: Mission 'public_event' / graph (TaskDependencyGraph) / RoadTask 'RT' / "
                                    "zone (Line) / coordinates["), errors[0]
        assert ", 0.0000000) is 4,70" in errors[0] and "km from the mission's centre (13.39" in errors[0], errors[0]
        assert errors[0].endswith("the median of its coordinates), farther than the limit of 50 km"), errors[0]
    assert not (tmp_path / "plan").exists()


def test_coordinates_within_50_km_of_the_centre_are_accepted_beyond_refused(ws):
    from flyaq.validate import validate_mission

    def mission(north_km):
        b = Builder(ws, "spread")
        d1 = b.drone("d1", -100, 0)
        b.task("field", b.rect(0, 0, 100, 100, 30), b.sweep(10.0), [d1], b.photo())
        b.nofly("far", -50, north_km * 1000, 50, north_km * 1000 + 100)
        return b.mission

    assert validate_mission(ws, mission(49.5)) == []
    problems = validate_mission(ws, mission(51.0))
    assert len(problems) == 1, problems  # the zone's four far vertices in one line, the farthest named
    assert problems[0].startswith("Mission 'spread' / context (Context) / NoFlyZone 'far' / base (Polygon) / "
                                  "vertices["), problems[0]
    assert " is 51.1 km from the mission's centre" in problems[0], problems[0]
    assert problems[0].endswith("farther than the limit of 50 km; so are 3 more coordinates of its Polygon"), \
        problems[0]


def test_the_centre_is_the_median_and_crosses_the_antimeridian():
    from flyaq.limits import distances_from_centre

    centre, far = distances_from_centre([(179.999, 10.0), (-179.999, 10.0), (179.9995, 10.0001), (0.0, -80.0)])
    assert abs(centre[0]) > 179.99 and centre[1] == 10.0, centre  # not 0 deg: the mean longitude would be
    assert far[:3].max() < 200 and far[3] > 9_000_000, far


def test_vertex_limits_of_one_polygon_one_line_and_the_context(ws, monkeypatch):
    from flyaq.validate import validate_mission
    from flyaq.validation import geometry  # the module of the size rules

    # the rule at a tenth of the limits (the same code; 100,000 coordinates would take seconds to build)
    MAX_ZONE_VERTICES, MAX_LINE_VERTICES, MAX_CONTEXT_VERTICES = 5_000, 2_000, 2_000
    monkeypatch.setattr(geometry, "MAX_ZONE_VERTICES", MAX_ZONE_VERTICES)
    monkeypatch.setattr(geometry, "MAX_LINE_VERTICES", MAX_LINE_VERTICES)
    monkeypatch.setattr(geometry, "MAX_CONTEXT_VERTICES", MAX_CONTEXT_VERTICES)

    b = Builder(ws, "sizes")
    d1, d2 = b.drone("d1", -400, 0), b.drone("d2", -400, 20)
    b.task("field", _circle(b, MAX_ZONE_VERTICES + 1, 200), b.sweep(10.0), [d1], b.photo())
    n = MAX_LINE_VERTICES + 1
    line = b.mk("mml", "Line", coordinates=_coords(b, [300 + i * 0.1 for i in range(n)], [0.0] * n, 25))
    b.task("road", line, b.sweep(10.0), [d2], b.photo())
    per_zone = MAX_CONTEXT_VERTICES // 4 + 1  # four zones, each well under the polygon limit, one vertex too many
    for i in range(4):
        b.mission.context.noFlyZones.append(b.mk("mml", "NoFlyZone", name=f"nf{i}",
                                                 base=_circle(b, per_zone, 20, 1000 + 100 * i, 1000, 0.0)))
    problems = validate_mission(ws, b.mission)
    assert problems == [
        f"Mission 'sizes' / graph (TaskDependencyGraph) / BasicTask 'field' / zone (Polygon): has "
        f"{MAX_ZONE_VERTICES + 1:,} vertices, more than the limit of {MAX_ZONE_VERTICES:,} for one polygon",
        f"Mission 'sizes' / graph (TaskDependencyGraph) / BasicTask 'road' / zone (Line): has "
        f"{MAX_LINE_VERTICES + 1:,} coordinates, more than the limit of {MAX_LINE_VERTICES:,} for one line",
        f"Mission 'sizes' / context (Context): its 4 no-fly zones and 0 obstacles have {4 * per_zone:,} vertices "
        f"in all, more than the limit of {MAX_CONTEXT_VERTICES:,}"], problems


def test_a_polygon_of_the_benchmark_size_is_within_the_limits(ws):
    # the README's Divide benchmark: a 20,000-vertex polygon (its holes are the 50 no-fly zones: 1,000 vertices)
    from flyaq.validate import validate_mission

    b = Builder(ws, "big")
    d1 = b.drone("d1", -400, 0)
    b.task("field", _circle(b, 20_000, 200), b.sweep(10.0), [d1], b.photo())
    for i in range(50):
        b.mission.context.noFlyZones.append(b.mk("mml", "NoFlyZone", name=f"h{i}",
                                                 base=_circle(b, 20, 3, -150 + 40 * (i % 8), -120 + 40 * (i // 8),
                                                              0.0)))
    assert validate_mission(ws, b.mission) == []
