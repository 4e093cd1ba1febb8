"""flyaq demo from an unrelated folder: bundled mission, transform, simulate, both checks, map, where things are."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_demo_runs_from_any_folder(tmp_path):
    code = "import sys; from flyaq.simulate.demo import run_demo; sys.exit(run_demo('out', live=False))"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    out = tmp_path / "out"
    for f in ("mission.qbl.xmi", "swarm.json", "telemetry.csv", "events.csv", "scripts/d1.py"):
        assert (out / f).is_file(), f
    assert "flight is safe" in r.stdout and "plan check: ok  flight: ok  flight check: ok" in r.stdout
    # the console wraps a long path at its width (80 columns without a terminal): a deeper temporary folder, as
    # under pytest-xdist (popen-gwN), put "out/map\n.html" and the telemetry path across two lines
    assert str((out / "telemetry.csv").resolve()) in r.stdout.replace("\n", "")
    photos = [line for line in (out / "events.csv").read_text().splitlines() if ",d1,photo," in line]
    # one image per planned photo point (the camera command of the drone model only), every point taken
    planned = int(re.search(r"d1 +\u2502 +\d+ \u2502 +\d+ \u2502 +\d+ \u2502 +(\d+) \u2502", r.stdout).group(1))
    assert planned >= 60 and len(photos) == planned
