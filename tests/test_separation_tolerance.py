"""Separation that holds in flight (issue 15, item 10): the planner keeps the minimum separation plus both drones'
tracking tolerances between paths that may be flown at the same time, and the telemetry check reports the flown
minimum against the mission's minimum."""

from __future__ import annotations

import re

import pytest
from helpers.cli import run_cli
from helpers.missions import Builder


def shared_field(ws, tolerance):
    """Two drones 15 m apart share one 120 m x 60 m photo grid (parts next to each other, transits side by side)."""
    b = Builder(ws, "tolerance")
    b.model.trackingTolerance = tolerance
    d1, d2 = b.drone("d1", 0.0, 0.0), b.drone("d2", 15.0, 0.0)
    b.task("field", b.rect(0.0, 40.0, 120.0, 100.0, 20.0), b.sweep(10.0), [d1, d2], b.photo())
    return b


def planned_minimum(ws, tmp_path, tolerance):
    src = shared_field(ws, tolerance).save(tmp_path / f"m{tolerance}.xmi")
    out = tmp_path / f"plan{tolerance}"
    r = run_cli("transform", src, "-o", out)
    assert r.returncode == 0, r.stderr
    r = run_cli("check", out)
    assert r.returncode == 0, r.stdout + r.stderr
    return out, float(re.search(r"min separation ([0-9.]+) m", r.stdout).group(1))


@pytest.mark.parametrize("tolerance", [0.5, 2.0])
def test_concurrent_paths_keep_the_minimum_plus_both_tolerances(ws, tmp_path, tolerance):
    _, gap = planned_minimum(ws, tmp_path, tolerance)
    assert gap >= 5.0 + 2 * tolerance - 1e-6


@pytest.mark.slow
def test_the_telemetry_check_reports_the_flown_minimum_against_the_missions(ws, tmp_path):
    from flyaq.simulate import simulate

    out, planned = planned_minimum(ws, tmp_path, 0.5)
    res = simulate(out, speedup=40.0, timeout=1200.0)
    assert res.code == 0, res.problems
    r = run_cli("check", out, "--telemetry")
    assert r.returncode == 0, r.stdout + r.stderr
    flown = float(re.search(r"closest approach ([0-9.]+) m \(minimum 5 m\)", r.stdout).group(1))
    assert flown >= 5.0
