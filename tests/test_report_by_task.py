"""The plan table's capture lines and the survey statistics, on a mission whose drones share tasks: each task's
line is made from that task's photos alone, whichever drones took them and in whatever order the drones fly them
(both group every drone's steps by task in one pass: a pass per task cost 2 s on the 100-drone benchmark)."""

from __future__ import annotations

from helpers.missions import Builder

from flyaq.cli import main as cli_main
from flyaq.export import plan_statistics
from flyaq.planfolder import load_plan_models
from flyaq.summary import summarize_qbl


def _main(argv):
    try:
        return cli_main(argv)
    except SystemExit as exc:
        return exc.code


def _mission(ws, path):
    # d1 and d2 share the in-flight survey 'west'; d2 then photographs 'east' hovering, alone
    b = Builder(ws)
    d1, d2 = b.drone("d1", -60.0, 0.0), b.drone("d2", -60.0, 20.0)
    west = b.mk("monitoring", "PhotoGridTask", name="west", zone=b.rect(0.0, -40.0, 80.0, 40.0), gridSize=20.0)
    east = b.mk("monitoring", "PhotoGridTask", name="east", zone=b.rect(120.0, -20.0, 160.0, 20.0), gridSize=20.0)
    east.capture = east.eClass.findEStructuralFeature("capture").eType.getEEnumLiteral("hover")
    for task, drones in ((west, (d1, d2)), (east, (d2,))):
        task.action = b.photo()
        task.drones.extend(drones)
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.extend([start, west, east, end])
    b.seq(start, west)
    b.seq(west, east)
    b.seq(east, end)
    return b.save(path)


def test_each_task_line_counts_its_own_photos_from_every_drone(ws, tmp_path, capsys, monkeypatch):
    from flyaq import cli

    monkeypatch.setattr(cli.console, "width", 200)  # the whole caption, whatever the terminal
    out = tmp_path / "plan"
    assert _main(["transform", str(_mission(ws, tmp_path / "mission.xmi")), "-o", str(out), "--no-scripts"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    # one line per photo task, in the mission's task order: the shared survey in flight, the other hovering
    west = text.index("task west: photos in flight, lane speed")
    east = text.index("task east: photos taken hovering at each point")
    assert west < east
    # the statistics' photos of each task are that task's photo steps summed over the drones that fly it
    _, mission, qbl = load_plan_models(ws, out)
    rows = summarize_qbl(qbl, mission=mission)
    shots = {}
    for r in rows:
        for s in r.segments:
            if s.action is not None and s.action_phase == "instant":
                shots.setdefault(s.task, set()).add(r.drone)
                shots[(s.task, "n")] = shots.get((s.task, "n"), 0) + 1
    assert shots["west"] == {"d1", "d2"} and shots["east"] == {"d2"}
    stats = {t["task"]: t for t in plan_statistics(ws, out)["tasks"]}
    assert stats["west"]["photos"] == shots[("west", "n")] > 0
    assert stats["east"]["photos"] == shots[("east", "n")] > 0
    assert stats["west"]["drones"] == ["d1", "d2"]
