"""flyaq check's full report, word for word, on stored plans broken by hand in every rule: the checker's speed-ups
(plain-data walks, STRtree candidates, cached enlargements, boxes united for the cells) change no verdict.

The plans (``tests/data/check_plans/``: the public event and search_then_sweep as ``flyaq transform`` made them)
are stored, not made by the planner here, so the test follows the checker only. Each case edits one copy of a plan
(:data:`CASES`); the expected report (``tests/data/check_reports/<case>.txt``) was written by the checker before
the speed-ups (commit 091ad48) from the same edited plans; only the run time at the end of the summary is left out.
"""

from __future__ import annotations

import io
import re
import shutil
from pathlib import Path

import pytest
from lxml import etree
from rich.console import Console

from flyaq.check.checker import run_check
from flyaq.workspace import Workspace

DATA = Path(__file__).resolve().parent / "data"
PLANS = DATA / "check_plans"
REPORTS = DATA / "check_reports"
XSI = "{http://www.w3.org/2001/XMLSchema-instance}type"
EAST_40M = 40.0 / (111_320.0 * 0.739)  # degrees of longitude for 40 m at latitude 42.35


def _ops(tree, drone, kind):
    """The operations of type ``kind`` in the behaviour of the ``drone``-th drone, in order."""
    beh = tree.getroot().findall("behaviours")[drone]
    return [op for op in beh.iter("operation") if op.get(XSI, "").endswith(":" + kind)]


def _zone_centre(folder, name, kind="noFlyZones"):
    mission = etree.parse(str(folder / "mission.xmi"))
    zone = next(z for z in mission.iter(kind) if z.get("name") == name)
    pts = [(float(v.get("longitude")), float(v.get("latitude"))) for v in zone.iter("vertices")]
    return sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)


def _goto_into_nf1(folder, tree):
    lon, lat = _zone_centre(folder, "NF1")
    gotos = _ops(tree, 2, "GoTo")
    pos = gotos[len(gotos) // 2].find("position")
    pos.set("longitude", repr(lon)), pos.set("latitude", repr(lat))


def _goto_through_the_crane(folder, tree):
    # a cover waypoint of d2 on the TV crew's obstacle (30 m high) at the task's 25 m
    lon, lat = _zone_centre(folder, "TV crew", "obstacles")
    pos = _ops(tree, 1, "GoTo")[30].find("position")
    pos.set("longitude", repr(lon)), pos.set("latitude", repr(lat))


def _above_ceiling(folder, tree):
    _ops(tree, 0, "GoTo")[10].find("position").set("altitude", "130.0")
    _ops(tree, 2, "TakeOff")[0].set("altitude", "150.0")


def _cover_gap(folder, tree):
    for op in _ops(tree, 0, "GoTo")[20:40]:
        pos = op.find("position")
        pos.set("longitude", repr(float(pos.get("longitude")) + EAST_40M))


def _drones_meet(folder, tree):
    a, b = _ops(tree, 0, "GoTo")[15].find("position"), _ops(tree, 1, "GoTo")[15].find("position")
    for attr in ("longitude", "latitude", "altitude"):
        b.set(attr, a.get(attr))


def _to_noop(op):
    for attr in list(op.attrib):
        del op.attrib[attr]
    op.set(XSI, "qbl:NoOp")
    for child in list(op):
        op.remove(child)


def _no_done_message(folder, tree):
    _to_noop(_ops(tree, 1, "Notify")[0])


def _no_landing(folder, tree):
    _to_noop(_ops(tree, 1, "Land")[0])


def _deadlock(folder, tree):
    for drone in (0, 1):
        for op in _ops(tree, drone, "Notify"):
            _to_noop(op)


def _wait_for_each_other(folder, tree):
    # each drone's Hover also waits for the other's done(sweep valley), sent to it only after the other's Hover
    for drone, other in ((0, 1), (1, 0)):
        hover = _ops(tree, drone, "Hover")[0]
        hover.set("messages", hover.get("messages") + f" //@messages.{2 + other}")
        _ops(tree, drone, "Notify")[-1].set("drones", f"//@drones.{other}")


#: case -> (stored plan, edit of its QBL tree, or None for the plan as it is)
CASES = {
    "public_event": ("public_event", None),
    "search_then_sweep": ("search_then_sweep", None),
    "goto_into_nf1": ("public_event", _goto_into_nf1),
    "goto_through_the_crane": ("public_event", _goto_through_the_crane),
    "above_ceiling": ("public_event", _above_ceiling),
    "cover_gap": ("public_event", _cover_gap),
    "drones_meet": ("public_event", _drones_meet),
    "no_done_message": ("public_event", _no_done_message),
    "no_landing": ("public_event", _no_landing),
    "deadlock": ("search_then_sweep", _deadlock),
    "wait_for_each_other": ("search_then_sweep", _wait_for_each_other),
}


def make_case(name, tmp_path) -> Path:
    """A copy of the case's stored plan in ``tmp_path / name``, edited."""
    plan, edit = CASES[name]
    folder = tmp_path / name
    shutil.copytree(PLANS / plan, folder)
    if edit is not None:
        tree = etree.parse(str(folder / "mission.qbl.xmi"))
        edit(folder, tree)
        tree.write(str(folder / "mission.qbl.xmi"), xml_declaration=True, encoding="UTF-8")
    return folder


def report(run_check, folder) -> str:
    """Exit status and full report of ``run_check`` on ``folder``, the folder's name and the run time left out."""
    buf = io.StringIO()
    code = run_check(Workspace(), folder, console=Console(file=buf, width=100_000, highlight=False, soft_wrap=True))
    text = buf.getvalue().rstrip("\n").replace(str(folder), "PLAN")
    # the static timeline (issue 15) came after these reports: its lines are tested in test_flight.py
    text = "\n".join(line for line in text.split("\n") if not line.startswith("timeline: "))
    return f"exit {code}\n" + re.sub(r", [0-9.]+ s$", ", <t> s", text, flags=re.M) + "\n"


@pytest.mark.parametrize("name", sorted(CASES))
def test_full_report_is_the_one_of_the_checker_before_the_speed_ups(name, tmp_path):
    got = report(run_check, make_case(name, tmp_path))
    assert got == (REPORTS / f"{name}.txt").read_text()


def test_the_cases_break_every_rule():
    # the expected reports are not all "safe": together they hold a violation of every kind the rules report
    kinds = set()
    for path in REPORTS.glob("*.txt"):
        for line in path.read_text().splitlines()[2:]:
            if not line.startswith("plan is"):
                kinds.add(line.split()[0])
    assert {"no-fly", "obstacle", "return", "ceiling", "coverage", "cover-point", "separation", "message", "landing",
            "deadlock"} <= kinds, kinds
