"""A plan folder is one unit (issue 13): transform replaces it whole, refuses folders that are not plans, refuses
derived files of another plan, turns output-folder problems and MemoryError into one line with exit 2, and leaves
the earlier plan intact whenever it fails."""

import errno
import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from helpers import EXAMPLES
from helpers.missions import Builder
from helpers.trees import tree_digests

import flyaq.transform as T
from flyaq import folderswap, planfolder
from flyaq.cli import main
from flyaq.resources import ModelSet
from flyaq.workspace import Workspace


def small_mission(path, drones, name="small", grid=10.0):
    """A sweep of a 60 m x 40 m field by ``drones`` drones (d1, d2, ...), saved at ``path``."""
    b = Builder(Workspace(), name)
    team = [b.drone(f"d{k + 1}", 0, 8 * k) for k in range(drones)]
    b.task("field", b.rect(40, -20, 100, 20, 20), b.sweep(grid), team, b.photo())
    return b.save(path)


def flyaq(capsys, *args):
    """``flyaq ARGS`` in this process: (exit status, stdout, stderr)."""
    with pytest.raises(SystemExit) as ended:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return ended.value.code, out, err


def tree(folder):
    """relative path -> SHA-256 of every file under ``folder`` (folders as '/'); {} for no folder."""
    return tree_digests(folder) or {}


def one_error_line(err, *words):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def leftovers(parent):
    return sorted(p.name for p in Path(parent).iterdir() if folderswap.TMP_TAG in p.name)


@pytest.fixture()
def missions(tmp_path):
    """Two different small missions: three drones, then two."""
    src = tmp_path / "src"
    src.mkdir()
    return small_mission(src / "three.xmi", 3, "three"), small_mission(src / "two.xmi", 2, "two")


@pytest.fixture()
def old_plan(tmp_path, missions, capsys):
    """tmp_path/plan: the three-drone plan with a flight, a map and the files of an earlier run, and its tree."""
    plan = tmp_path / "plan"
    code, _, err = flyaq(capsys, "transform", missions[0], "-o", plan)
    assert code == 0, err
    digest = planfolder.plan_digest(plan)
    (plan / "telemetry.csv").write_text(planfolder.csv_stamp(digest) + "time,drone\n")
    (plan / "events.csv").write_text(planfolder.csv_stamp(digest) + "time,drone,kind\n")
    (plan / "map.html").write_text("<html>old tracks</html>")
    return plan, tree(plan)


# ---- deliverables 1-2: the whole folder replaced, non-plans refused ------------------------------------------------
def test_a_plan_over_an_earlier_plan_leaves_nothing_of_it(tmp_path, missions, old_plan, capsys):
    plan, before = old_plan
    assert (plan / "scripts" / "d3.py").is_file()
    code, out, err = flyaq(capsys, "transform", missions[1], "-o", plan)
    assert code == 0, err
    names = set(tree(plan))
    for stale in ("telemetry.csv", "events.csv", "map.html", "scripts/d3.py"):
        assert stale not in names, stale
    assert {"scripts/d1.py", "scripts/d2.py", "swarm.json", planfolder.MANIFEST} <= names
    # the manifest names the new models (the digest the derived files are checked against)
    manifest = planfolder.read_manifest(plan)
    assert manifest == planfolder.manifest_for(plan) and manifest["digest"] != before[planfolder.MANIFEST]
    assert json.loads((plan / "swarm.json").read_text())["drones"] and leftovers(tmp_path) == []
    # the models, two scripts, the runtime, swarm.json and the manifest
    assert f"wrote {len(T.OUTPUT_FILES) + 5} files into {plan}" in " ".join(out.split())


def test_a_non_empty_folder_that_is_no_plan_is_refused_without_force(tmp_path, missions, capsys):
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "chapter1.tex").write_text("precious")
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", mine)
    assert code == 2
    one_error_line(err, str(mine), "--force")
    assert tree(mine) == {"chapter1.tex": hashlib.sha256(b"precious").hexdigest()}
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", mine, "--force")
    assert code == 0, err
    assert not (mine / "chapter1.tex").exists() and planfolder.is_plan_folder(mine)
    # an empty folder needs no --force
    (tmp_path / "empty").mkdir()
    assert flyaq(capsys, "transform", missions[1], "-o", tmp_path / "empty")[0] == 0


def test_the_input_mission_inside_the_target_is_refused(tmp_path, old_plan, capsys):
    plan, before = old_plan
    inside = plan / "sub" / "m.xmi"
    inside.parent.mkdir()
    small_mission(inside, 2)
    code, _, err = flyaq(capsys, "transform", inside, "-o", plan)
    assert code == 2
    one_error_line(err, "overwrite the input mission")
    assert inside.is_file() and (plan / "scripts" / "d3.py").is_file()


def test_a_link_to_a_plan_folder_stays_a_link_to_the_new_plan(tmp_path, missions, old_plan, capsys):
    plan, _ = old_plan
    link = tmp_path / "current"
    link.symlink_to(plan)
    assert flyaq(capsys, "transform", missions[1], "-o", link)[0] == 0
    assert link.is_symlink() and not (plan / "scripts" / "d3.py").exists() and (plan / "scripts" / "d2.py").exists()


def test_generate_replaces_scripts_and_swarm_together_and_keeps_the_manifest(tmp_path, old_plan, capsys):
    plan, before = old_plan
    (plan / "scripts" / "gone.py").write_text("# a script of a drone the plan no longer has\n")
    os.chmod(plan, 0o751)
    # generate takes --extension as every command does
    code, out, err = flyaq(capsys, "generate", plan, "--extension", EXAMPLES / "extensions" / "solar")
    assert code == 0, err
    after = tree(plan)
    assert "scripts/gone.py" not in after
    assert {k: v for k, v in after.items() if not k.startswith("scripts/")} == \
           {k: v for k, v in before.items() if not k.startswith("scripts/")}  # models, manifest, flight kept
    assert after["scripts/d3.py"] == before["scripts/d3.py"]
    assert os.stat(plan).st_mode & 0o777 == 0o751 and leftovers(tmp_path) == []
    planfolder.require_same_plan_csvs(plan)  # the flight still belongs to this plan


def test_stale_temporary_folders_of_dead_owners_are_removed_and_live_ones_kept(tmp_path, missions, capsys):
    plan = tmp_path / "plan"
    dead = subprocess.Popen(["true"])
    dead.wait()  # a pid that is no longer running
    prefix = folderswap.staging_prefix(plan)
    stale = tmp_path / f"{prefix}{dead.pid}-0-abcd"
    live = tmp_path / f"{prefix}{os.getpid()}-{folderswap._start_time(os.getpid())}-beef"
    other = tmp_path / f".other{folderswap.TMP_TAG}{dead.pid}-0-abcd"
    for d in (stale, live, other):
        (d / "scripts").mkdir(parents=True)
    assert flyaq(capsys, "transform", missions[1], "-o", plan)[0] == 0
    assert not stale.exists() and live.exists() and other.exists()


# ---- deliverable 3: derived files of another plan are refused -------------------------------------------------------
@pytest.mark.parametrize("name", ["telemetry.csv", "events.csv"])
def test_flight_records_of_another_plan_are_refused(old_plan, capsys, name):
    plan, _ = old_plan
    path = plan / name
    path.write_text(planfolder.csv_stamp("0" * 64) + path.read_text().split("\n", 1)[1])
    commands = [("check", plan, "--telemetry"), ("timeline", plan, "--telemetry")]
    if name == "telemetry.csv":
        commands.append(("map", plan))
    for args in commands:
        code, _, err = flyaq(capsys, *args)
        assert code == 2, args
        one_error_line(err, str(path), "another plan", "000000000000")
    assert not (plan / "timeline.png").exists() and (plan / "map.html").read_text() == "<html>old tracks</html>"


def test_an_unstamped_flight_of_a_plan_without_manifest_is_still_read(old_plan):
    # plan folders written before manifests (tests/data) keep working; a stamped file needs the plan it names
    plan, _ = old_plan
    (plan / planfolder.MANIFEST).unlink()
    (plan / "telemetry.csv").write_text("time,drone\n")
    (plan / "events.csv").write_text("time,drone,kind\n")
    planfolder.require_same_plan_csvs(plan)
    (plan / "events.csv").write_text(planfolder.csv_stamp("1" * 64) + "time,drone,kind\n")
    with pytest.raises(planfolder.FlyaqError, match="events.csv: belongs to plan 111111111111"):
        planfolder.require_same_plan_csvs(plan)


def test_the_csv_readers_skip_the_stamp_line(tmp_path):
    from flyaq.check.telemetry import read_events, read_telemetry

    stamp = planfolder.csv_stamp("ab" * 32)
    (tmp_path / "telemetry.csv").write_text(
        stamp + "time,drone,latitude,longitude,altitude,heading,groundspeed,mode,armed,battery\n"
                "1.0,d1,42.35,13.4,10,0,0,GUIDED,1,90\n0.5,d1,42.35,13.4,5,0,0,GUIDED,1,91\n")
    (tmp_path / "events.csv").write_text(
        stamp + "time,drone,kind,detail,latitude,longitude,altitude\n2.0,d1,photo,\"#1\",42.35,13.4,oops\n")
    track = read_telemetry(tmp_path / "telemetry.csv")["d1"]
    assert list(track.t) == [0.5, 1.0] and list(track.lonlatalt[:, 2]) == [5.0, 10.0]
    # line numbers in errors count the stamp line, as an editor does
    with pytest.raises(planfolder.FlyaqError, match=r"events.csv line 3: altitude 'oops' is not a number"):
        read_events(tmp_path / "events.csv")


# ---- deliverable 4: output-folder problems, one line, nothing replaced ----------------------------------------------
def _immutable(path, monkeypatch_cleanup):
    """Make ``path`` unwritable even for root (chmod, and chattr +i where root); skip where neither works."""
    os.chmod(path, 0o555)
    monkeypatch_cleanup.append(lambda: os.chmod(path, 0o755))
    if os.geteuid() == 0 and shutil.which("chattr"):
        if subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode == 0:
            monkeypatch_cleanup.append(lambda: subprocess.run(["chattr", "-i", str(path)], check=True))
    probe = Path(path) / ".probe"
    try:
        probe.write_text("")
    except OSError:
        return
    probe.unlink()
    pytest.skip("cannot make a folder read-only here")


@pytest.fixture()
def undo():
    actions = []
    yield actions
    for action in reversed(actions):
        action()


def test_a_read_only_scripts_folder_replaces_nothing(tmp_path, missions, old_plan, capsys, undo):
    plan, before = old_plan
    _immutable(plan / "scripts", undo)
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", plan)
    assert code == 2
    one_error_line(err, str(plan / "scripts"), "nothing replaced")
    assert tree(plan) == before and leftovers(tmp_path) == []
    code, _, err = flyaq(capsys, "generate", plan)
    assert code == 2
    one_error_line(err, str(plan / "scripts"))
    assert tree(plan) == before and leftovers(tmp_path) == []


def test_a_read_only_parent_replaces_nothing(tmp_path, missions, capsys, undo):
    parent = tmp_path / "ro"
    parent.mkdir()
    plan = parent / "plan"
    assert flyaq(capsys, "transform", missions[0], "-o", plan)[0] == 0
    before = tree(plan)
    _immutable(parent, undo)
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", plan)
    assert code == 2
    one_error_line(err, str(parent), "cannot write the plan")
    assert tree(plan) == before and leftovers(parent) == []


def test_a_dangling_link_and_a_file_as_parent_are_one_line(tmp_path, missions, capsys):
    link = tmp_path / "dangling"
    link.symlink_to(tmp_path / "nowhere")
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", link)
    assert code == 2
    one_error_line(err, str(link), "symbolic link", "does not exist")
    assert not (tmp_path / "nowhere").exists()
    (tmp_path / "afile").write_text("x")
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", tmp_path / "afile" / "plan")
    assert code == 2
    one_error_line(err, "afile", "not a folder")
    assert leftovers(tmp_path) == [] and (tmp_path / "afile").read_text() == "x"


def test_a_full_device_replaces_nothing(tmp_path, missions, old_plan, capsys, monkeypatch):
    plan, before = old_plan
    real = ModelSet.save

    def save(self, root, path, *a, **k):
        if Path(path).name == "trace.xmi":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(self, root, path, *a, **k)

    monkeypatch.setattr(ModelSet, "save", save)
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", plan)
    assert code == 2
    # the file is named as the plan's, not by its temporary path
    one_error_line(err, f"{plan / 'trace.xmi'}: cannot write the plan: No space left on device")
    assert tree(plan) == before and leftovers(tmp_path) == []


def test_where_folders_cannot_be_exchanged_nothing_is_replaced(tmp_path, missions, old_plan, capsys, monkeypatch):
    plan, before = old_plan

    def unsupported(a, b):
        raise OSError(errno.EINVAL, os.strerror(errno.EINVAL), str(a))

    monkeypatch.setattr(folderswap, "exchange", unsupported)
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", plan)
    assert code == 2
    one_error_line(err, str(plan), "atomically", "nothing replaced")
    assert tree(plan) == before and leftovers(tmp_path) == []


def test_exchange_swaps_two_folders(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    (a / "x").mkdir(parents=True)
    (b / "y").mkdir(parents=True)
    folderswap.exchange(a, b)
    assert (a / "y").is_dir() and (b / "x").is_dir() and not (a / "x").exists()
    with pytest.raises(OSError) as failed:
        folderswap.exchange(a, tmp_path / "missing")
    assert failed.value.errno == errno.ENOENT


# ---- deliverable 5: out of memory ----------------------------------------------------------------------------------
def test_out_of_memory_is_one_line_and_writes_nothing(tmp_path, missions, old_plan, capsys, monkeypatch):
    plan, before = old_plan
    import numpy as np

    def exhausted(*a, **k):
        np.empty((1 << 42,), dtype=np.float64)  # 32 TiB: numpy's own MemoryError subclass, with its message

    monkeypatch.setattr(T, "plan_mission", exhausted)
    code, out, err = flyaq(capsys, "transform", missions[1], "-o", plan)
    assert code == 2
    one_error_line(err, "out of memory while planning (Divide, Appr, Cover)", "Unable to allocate", "nothing written")
    assert tree(plan) == before and leftovers(tmp_path) == []
    # late, with the temporary folder full: removed all the same
    monkeypatch.undo()
    monkeypatch.setattr(T, "_generate", lambda *a: (_ for _ in ()).throw(MemoryError()))
    code, _, err = flyaq(capsys, "transform", missions[1], "-o", tmp_path / "new")
    assert code == 2
    one_error_line(err, "out of memory while generating the scripts; nothing written")
    assert not (tmp_path / "new").exists() and leftovers(tmp_path) == []


def test_out_of_memory_in_check_is_one_line(old_plan, capsys, monkeypatch):
    plan, _ = old_plan
    import flyaq.check as C

    monkeypatch.setattr(C, "run_check", lambda *a, **k: (_ for _ in ()).throw(MemoryError()))
    code, _, err = flyaq(capsys, "check", plan)
    assert code == 2
    one_error_line(err, "out of memory while running flyaq check")


def test_a_plan_being_flown_is_not_replaced(tmp_path, missions, old_plan, capsys):
    from flyaq.simulate.procs import lock_plan

    plan, _ = old_plan
    lock = lock_plan(plan)  # as flyaq simulate holds it while it flies the plan
    try:
        before = tree(plan)
        for args in (("transform", missions[1], "-o", plan), ("generate", plan)):
            code, _, err = flyaq(capsys, *args)
            assert code == 2, args
            one_error_line(err, str(plan), "in use by another flyaq process", "nothing replaced")
            assert tree(plan) == before and leftovers(tmp_path) == []
    finally:
        lock.close()
    assert flyaq(capsys, "transform", missions[1], "-o", plan)[0] == 0  # once the flight is over
