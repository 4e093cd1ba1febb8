"""Fixtures and settings of the whole suite; shared helper code lives in tests/helpers/ (imported by the test
modules, which never import each other)."""

import gc
import os
import shutil
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# tests/ on sys.path, so `import helpers` works under any --import-mode (pytest's default already puts it there)
TESTS = str(Path(__file__).resolve().parent)
if TESTS not in sys.path:
    sys.path.insert(0, TESTS)

from helpers import REPO  # noqa: E402
from helpers.flights import make_plan  # noqa: E402
from helpers.shared import made_once, shared_root  # noqa: E402
# still importable from here for test modules written before tests/helpers/ (test_code_shape flags such imports)
from helpers import EXAMPLES  # noqa: E402,F401
from helpers.cli import run_cli  # noqa: E402,F401

# Property tests run 100 examples per property in the normal suite ("ci"), 500 when asked for ("deep":
# HYPOTHESIS_PROFILE=deep, as `python benchmarks/run.py --deep` does); a test that needs fewer says so itself.
settings.register_profile("ci", max_examples=100, deadline=None)
settings.register_profile("deep", max_examples=500, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(autouse=True)
def _nothing_left_frozen():
    """A command run in process (flyaq.cli) freezes what it made (flyaq.models.gcpause: a command line run ends
    soon after); each test starts with nothing frozen instead, whatever ran before it in its worker. Under
    pytest-xdist, 2,357,281 objects left frozen by earlier tests of a worker lost 255 (freed) while test_fresh's
    paused_gc test counted them, and it failed; a worker also runs execnet's I/O thread beside the tests."""
    yield
    if gc.get_freeze_count():
        gc.unfreeze()


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture()
def ws():
    from flyaq.workspace import Workspace

    return Workspace()


@pytest.fixture(scope="session")
def plan_templates(tmp_path_factory):
    """Synthetic plans transformed once per run (by one xdist worker, helpers.shared): (kind, n, options) -> plan
    folder. Never flown or changed (plan_factory hands out copies), so a test cannot see another's run."""
    root = shared_root(tmp_path_factory, "plan-templates")

    def template(kind, n, **kw):
        key = "-".join([kind, str(n), *(f"{k}={v}" for k, v in sorted(kw.items()))])
        return made_once(root, key, lambda folder: make_plan(folder, kind, n, **kw))

    return template


@pytest.fixture(scope="session")
def example_plans(tmp_path_factory):
    """example_plans(name) -> the plan folder of examples/NAME/mission.xmi, transformed once per run (by one xdist
    worker) without scripts. Shared by every test that asks: read it only; a test that writes into a plan copies
    it first."""
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    root = shared_root(tmp_path_factory, "example-plans")

    def make(folder, name):
        transform(Workspace(), EXAMPLES / name / "mission.xmi", folder / "plan", scripts=False)
        return folder / "plan"

    return lambda name: made_once(root, name.replace("/", "+"), lambda folder: make(folder, name))


@pytest.fixture()
def plan_factory(tmp_path, plan_templates):
    """plan_factory(kind, n=...) -> a transformed synthetic plan folder (flyaq.simulate.synthetic) in tmp_path:
    a copy of the session's one transform of that mission (the plan holds no absolute path)."""
    def make(kind, n=2, **kw):
        template = plan_templates(kind, n, **kw)
        out = tmp_path / template.name
        shutil.copytree(template, out, symlinks=True)
        return out

    return make


@pytest.fixture
def rig_factory(tmp_path):
    """rig_factory(**kw) -> a helpers.rig.Rig flying in tmp_path; every rig made is closed after the test."""
    from helpers.rig import Rig

    rigs = []

    def make(**kw):
        r = Rig(tmp_path, **kw)
        rigs.append(r)
        return r

    yield make
    for r in rigs:
        r.close()


# -- running the suite on several cores (pytest-xdist, `-n auto` in pyproject's addopts: cores + 1 workers) ------------

_SHARED_SCOPES = ("module", "class", "package")


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker more than the machine has cores. The simulated flights spend much of their wall time
    waiting on the vehicles' clock (lock step at 40-80x), so a third worker fills the two cores: on the project's
    2-core machine the suite took 391 s with 2 workers and 331 s with 3 (1024 tests, both passing). An explicit
    ``-n N`` or PYTEST_XDIST_AUTO_NUM_WORKERS still wins."""
    env = os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS")
    if env:
        return int(env)
    return (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1) + 1


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Order and group the tests for pytest-xdist's loadgroup scheduler (and keep a one-process run the same).

    The modules that fly simulations or run external clients (a test marked slow) come first, then those with a
    property test (hypothesis: 100 examples), each module's tests in their own order: the scheduler hands out
    tests in this order to whichever worker is free, so the longest start early and short ones fill the end
    instead of one flight or property running alone at the end of the run. A test
    using a module- or class-scoped fixture joins its module's xdist_group, so that fixture is made once in one
    worker instead of once per worker (and again each time a worker came back to the module)."""
    rank = {}  # module name -> 0 (a slow test), 1 (a property test), 2
    for item in items:
        module = getattr(getattr(item, "module", None), "__name__", None)
        kind = 0 if item.get_closest_marker("slow") is not None else \
            1 if getattr(getattr(item, "obj", None), "is_hypothesis_test", False) else 2
        rank[module] = min(rank.get(module, 2), kind)
    items.sort(key=lambda item: rank[getattr(getattr(item, "module", None), "__name__", None)])
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        defs = info.name2fixturedefs.items() if info is not None else ()
        shared = sorted(name for name, d in defs if d and d[-1].scope in _SHARED_SCOPES)
        if shared:
            # one group per instance of a parametrized module fixture (each instance is made apart anyway); no
            # brackets in the name: xdist reads a group name ending in "]" as part of a parametrized test's id
            indices = getattr(getattr(item, "callspec", None), "indices", {})
            which = ",".join(f"{name}{indices[name]}" for name in shared if name in indices)
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0] + (f":{which}" if which else "")))


# The fuzzer's table of outcomes, printed at the end of the test log, passing or not. The test records it as a
# property of its report (record_property("fuzz_table", ...)): under xdist the test runs in a worker, and only
# the reports reach this process.
FUZZ_TABLES = []


def pytest_runtest_logreport(report):
    if report.when == "call":
        FUZZ_TABLES.extend(value for key, value in report.user_properties if key == "fuzz_table")


def pytest_terminal_summary(terminalreporter):
    for table in FUZZ_TABLES:
        terminalreporter.write_sep("=", "mutation fuzzer (tests/test_fuzz.py)")
        terminalreporter.write_line(table)
