"""The self-check of a large plan runs in a process of its own (flyaq.check.worker) while transform writes the
files: its refusal, or a process that gives no verdict, leaves the earlier plan in place and nothing else; a clean
plan is written as with the rules run in place."""

from __future__ import annotations

import hashlib
import sys

import numpy as np
import pytest
from shapely.geometry import LineString

from helpers import EXAMPLES
from helpers.missions import nofly_centre_local
from flyaq import background, selfcheck
from flyaq.errors import FlyaqError
from flyaq.geometry import registry
from flyaq.transform import transform
from flyaq.workspace import Workspace

PUBLIC_EVENT = EXAMPLES / "public_event" / "mission.xmi"

pytestmark = pytest.mark.skipif(background.usable_cores() < 2, reason="needs two cores")


@pytest.fixture()
def in_a_child(monkeypatch):
    """Every plan's rules run in a worker process (not only the large ones'); the list of checks started."""
    started = []

    class Spy(selfcheck.PendingCheck):
        def __init__(self, *args):
            super().__init__(*args)
            started.append(self)

    monkeypatch.setattr(selfcheck, "BACKGROUND_MIN_TRANSITIONS", 0)
    monkeypatch.setattr(selfcheck, "PendingCheck", Spy)
    return started


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def into_nf1():
    """A registered Cover that also visits the centre of NF1 on the road task: a plan the checker refuses."""
    ws = Workspace()
    mission = ws.load_mission(PUBLIC_EVENT)
    x, y = nofly_centre_local(mission, "NF1")
    default = registry.get("cover")

    @registry.register("cover", "test-background-into-nf1")
    def cover(start, zone, d, *, heading=None, lane_angle=None):
        got = np.asarray(default(start, zone, d, heading=heading, lane_angle=lane_angle), float)
        if not isinstance(zone, LineString):
            return got
        return np.vstack([got[:1], [[float(x), float(y), got[0, 2], 0.0]], got[1:]])

    return {"cover": "test-background-into-nf1"}


def test_a_refusal_from_the_child_leaves_the_earlier_plan_and_nothing_else(tmp_path, in_a_child, into_nf1):
    out = tmp_path / "plan"
    transform(Workspace(), PUBLIC_EVENT, out, scripts=False)
    before = _digests(out)
    with pytest.raises(FlyaqError) as err:
        transform(Workspace(), PUBLIC_EVENT, out, algorithms=into_nf1, scripts=False)
    msg = str(err.value)
    assert len(in_a_child) == 2  # both plans were checked in a child
    assert "\n" not in msg and msg.startswith("the plan fails its own check, nothing written: no-fly"), msg
    assert _digests(out) == before  # the refused plan was never swapped in
    assert [p.name for p in tmp_path.iterdir()] == ["plan"]  # no temporary folder left


@pytest.mark.parametrize("worker, why", [
    ("import os, signal; os.kill(os.getpid(), signal.SIGKILL)", "was killed by signal 9"),
    ("import sys; sys.stderr.write('ValueError: boom'); sys.exit(1)", "exited with status 1: ValueError: boom"),
    ("import sys; sys.stdout.write('not a pickle')", "sent no readable verdict")])
def test_a_worker_that_gives_no_verdict_is_an_error_not_a_pass(tmp_path, in_a_child, monkeypatch, worker, why):
    monkeypatch.setattr(selfcheck, "WORKER", (sys.executable, "-c", worker))
    out = tmp_path / "plan"
    with pytest.raises(FlyaqError) as err:
        transform(Workspace(), PUBLIC_EVENT, out, scripts=False)
    assert str(err.value) == f"the plan's self-check gave no verdict (its process {why}); nothing written"
    assert in_a_child and list(tmp_path.iterdir()) == []


def test_a_clean_plan_checked_in_a_child_is_the_plan_checked_in_place(tmp_path, in_a_child, monkeypatch):
    timings = {}
    transform(Workspace(), PUBLIC_EVENT, tmp_path / "child", scripts=False, timings=timings)
    assert len(in_a_child) == 1 and timings["selfcheck-child"] > 0
    monkeypatch.setattr(selfcheck, "BACKGROUND_MIN_TRANSITIONS", 10 ** 9)
    transform(Workspace(), PUBLIC_EVENT, tmp_path / "here", scripts=False)
    assert len(in_a_child) == 1
    child, here = _digests(tmp_path / "child"), _digests(tmp_path / "here")
    assert child.keys() == here.keys()
    assert {k for k in child if child[k] != here[k]} <= {"flyaq-plan.json"}  # the manifest names its own folder
