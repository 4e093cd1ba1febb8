"""Resource limits: a plan too big for the machine and a context of too many zones are refused up front, in one
line that gives the numbers and the way to raise the limit; nothing is written."""

import pytest

from conftest import EXAMPLES, run_cli
from flyaq.errors import FlyaqError
from flyaq.limits import Limits, check_limits, estimated_bytes, using_limits
from flyaq.resources import MAX_CONTEXT_ZONES
from flyaq.transform import transform
from missions import Builder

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
