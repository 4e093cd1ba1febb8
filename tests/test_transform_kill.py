"""``flyaq transform`` SIGKILLed at many points over an earlier, different plan (issue 13): the folder always holds
the old plan or the new one, byte for byte, and within a few seconds no temporary folder is left.

A driver process imports flyaq once, then forks one child per run that runs ``flyaq transform`` (``main``); the
driver kills it after a delay (12 delays spread over the run's measured duration) or the child kills itself at an
exact point (monkeypatched in the child only: once the scripts are written, at the manifest, before and after the
exchange, in the middle of removing the old plan, before and after the rename into a new folder)."""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import REPO
from helpers.trees import tree_digests

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")]

DRIVER = r'''
import json, os, signal, sys, time
sys.path.insert(0, sys.argv[1])
from helpers.missions import Builder
import shutil
import flyaq.transform as T
from flyaq import folderswap
from flyaq.cli import main
from flyaq.workspace import Workspace

work = sys.argv[2]

def mission(path, drones, name):
    b = Builder(Workspace(), name)
    team = [b.drone(f"d{k + 1}", 0, 8 * k) for k in range(drones)]
    b.task("field", b.rect(40, -20, 100, 20, 20), b.sweep(8.0), team, b.photo())
    return b.save(path)

def die():
    os.kill(os.getpid(), signal.SIGKILL)

def hook(name):
    # the child kills itself exactly there (this process is a fork: nothing leaks into the driver)
    real_exchange, real_rename = folderswap.exchange, os.rename
    if name == "before-exchange":
        folderswap.exchange = lambda a, b: die()
    elif name == "after-exchange":
        folderswap.exchange = lambda a, b: (real_exchange(a, b), die())
    elif name == "during-remove":
        def partial(path):
            for dirpath, _, files in os.walk(path):
                for f in files[:2]:
                    os.unlink(os.path.join(dirpath, f))
            die()
        folderswap._remove_tree = partial
    elif name == "after-scripts":  # the temporary folder holds the models and the scripts
        real_generate = T._generate
        T._generate = lambda *a: (real_generate(*a), die())
    elif name == "at-manifest":  # the last file of the new plan
        T.manifest_for = lambda folder: die()
    elif name == "before-rename":
        folderswap.os.rename = lambda a, b: die()
    elif name == "after-rename":
        folderswap.os.rename = lambda a, b: (real_rename(a, b), die())

def run(args, name=None, delay=None):
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1); os.dup2(null, 2)
        if name:
            hook(name)
        try:
            main(args)
        except SystemExit as e:
            os._exit(e.code or 0)
        os._exit(3)
    if delay is not None:
        time.sleep(delay)
        os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status), time.perf_counter() - t0

# the generator's data files are read once: a template or runtime edited while the test runs must not make the
# references differ from the runs
from flyaq.generate import render
_runtime, _envs, _make_environment = render.runtime_source(), {}, render.make_environment
render.runtime_source = lambda: _runtime
def frozen_environment(flavor):
    if flavor not in _envs:
        _envs[flavor] = _make_environment(flavor)
        _envs[flavor].auto_reload = False
    return _envs[flavor]
render.make_environment = frozen_environment

old = mission(f"{work}/old.xmi", 3, "old")
new = mission(f"{work}/new.xmi", 4, "new")
plan = f"{work}/plan"
assert run(["transform", old, "-o", f"{work}/ref-old"])[0] == 0
assert run(["transform", new, "-o", f"{work}/ref-new"])[0] == 0
shutil.copytree(f"{work}/ref-old", plan)
code, seconds = run(["transform", new, "-o", plan])  # warm: the work of every killed run, over the old plan
assert code == 0
print(json.dumps({"duration": seconds}), flush=True)
for line in sys.stdin:
    cmd = json.loads(line)
    code, seconds = run(["transform", new, "-o", plan], cmd.get("hook"), cmd.get("delay"))
    print(json.dumps({"code": code, "seconds": seconds}), flush=True)
'''


def tree(folder):
    return tree_digests(folder)


def temporaries(work):
    return [p.name for p in Path(work).iterdir() if ".flyaq-tmp-" in p.name]


def test_transform_killed_anywhere_leaves_the_old_plan_or_the_new_one(tmp_path):
    work, plan = tmp_path, tmp_path / "plan"
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(REPO / "tests"), str(work)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, cwd=work)
    try:
        duration = json.loads(driver.stdout.readline())["duration"]
        old, new = tree(work / "ref-old"), tree(work / "ref-new")
        assert old != new and "scripts/d4.py" in new and "scripts/d4.py" not in old
        # over 1.5 times the warm run: a killed run is slower when the two cores are shared
        runs = [{"delay": duration * k / 11 * 1.5} for k in range(12)]
        runs += [{"hook": h} for h in ("after-scripts", "at-manifest", "before-exchange", "after-exchange",
                                        "during-remove")]
        runs += [{"hook": h, "fresh": True} for h in ("before-rename", "after-rename")]
        outcomes = []
        for cmd in runs:
            shutil.rmtree(plan, ignore_errors=True)
            if not cmd.get("fresh"):
                shutil.copytree(work / "ref-old", plan)
            driver.stdin.write(json.dumps(cmd) + "\n")
            driver.stdin.flush()
            code = json.loads(driver.stdout.readline())["code"]
            got = tree(plan)
            state = "new" if got == new else "old" if got == old else "absent" if got is None else "MIX"
            diff = None if state != "MIX" else sorted(k for k in set(got) | set(new) if got.get(k) != new.get(k))
            assert state in (("absent", "new") if cmd.get("fresh") else ("old", "new")), (cmd, code, state, diff)
            deadline = time.monotonic() + 5
            while temporaries(work) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert temporaries(work) == [], (cmd, temporaries(work))
            outcomes.append((cmd, code, state))
        print(f"run {duration:.2f} s;", "; ".join(f"{c.get('hook') or round(c['delay'], 2)}: {s} ({k})"
                                                 for c, k, s in outcomes))
        by_hook = {c["hook"]: s for c, _, s in outcomes if "hook" in c}
        assert by_hook == {"after-scripts": "old", "at-manifest": "old", "before-exchange": "old",
                           "after-exchange": "new", "during-remove": "new", "before-rename": "absent",
                           "after-rename": "new"}
        # killed at once: the old plan (where the later delays land depends on the machine's load)
        assert outcomes[0][2] == "old"
    finally:
        driver.stdin.close()
        driver.wait(timeout=30)
