"""The planner never writes a plan its own checker refuses: flyaq check's criteria run on the models first."""

import re

import numpy as np
import pytest
from shapely.geometry import LineString

from helpers import EXAMPLES
from helpers.missions import nofly_centre_local
from helpers.cli import run_cli
from flyaq.errors import FlyaqError
from flyaq.geometry import registry
from flyaq.transform import transform

PUBLIC_EVENT = EXAMPLES / "public_event" / "mission.xmi"


def _with_grid(tmp_path, grid):
    text = PUBLIC_EVENT.read_text()
    assert 'gridSize="10.0"' in text
    path = tmp_path / f"grid{grid}.xmi"
    path.write_text(text.replace('gridSize="10.0"', f'gridSize="{grid:.1f}"', 1))
    return path


@pytest.mark.parametrize("grid", [1, 2, 3, 4])
def test_a_grid_finer_than_the_separation_is_planned_safe_or_refused_in_one_line(tmp_path, grid):
    out = tmp_path / "plan"
    r = run_cli("transform", _with_grid(tmp_path, grid), "-o", out, "--no-scripts")
    if r.returncode == 0:
        c = run_cli("check", out)
        assert c.returncode == 0, c.stdout + c.stderr
        return
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    line = lines[0]
    assert line.startswith("error: task 'PGT' (drones 'd1', 'd2', "), line
    assert f"grid {grid} m, minimum separation 5 m" in line, line
    assert re.search(r"covers \d+\.\d % of its free area, 99\.5 % needed", line), line
    assert not out.exists() and list(tmp_path.iterdir()) == [tmp_path / f"grid{grid}.xmi"]


def test_the_bundled_grid_passes_the_self_check_and_flyaq_check(tmp_path):
    out = tmp_path / "plan"
    r = run_cli("transform", PUBLIC_EVENT, "-o", out, "--no-scripts", "--timings")
    assert r.returncode == 0, r.stderr
    assert "selfcheck" in r.stdout
    assert run_cli("check", out).returncode == 0


def test_a_cover_point_in_a_no_fly_zone_is_refused_before_writing(ws, tmp_path):
    # a registered Cover that also visits the centre of NF1 (between the first two points of the road task): the checker's zone criterion refuses the plan
    mission = ws.load_mission(PUBLIC_EVENT)
    x, y = nofly_centre_local(mission, "NF1")
    default = registry.get("cover")

    @registry.register("cover", "test-into-nf1")
    def into_nf1(start, zone, d, *, heading=None, lane_angle=None):
        pts = np.asarray(default(start, zone, d, heading=heading, lane_angle=lane_angle), float)
        if not isinstance(zone, LineString):  # the road task of d3 only (the square's drones keep apart)
            return pts
        return np.vstack([pts[:1], [[float(x), float(y), pts[0, 2], 0.0]], pts[1:]])

    out = tmp_path / "plan"
    with pytest.raises(FlyaqError) as err:
        transform(ws, PUBLIC_EVENT, out, algorithms={"cover": "test-into-nf1"}, scripts=False)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("the plan fails its own check, nothing written: no-fly  drone d"), msg
    assert "NF1" in msg
    assert not out.exists()
