import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# Property tests run 100 examples per property in the normal suite ("ci"), 500 when asked for ("deep":
# HYPOTHESIS_PROFILE=deep, as `python benchmarks/run.py --deep` does); a test that needs fewer says so itself.
settings.register_profile("ci", max_examples=100, deadline=None)
settings.register_profile("deep", max_examples=500, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture()
def ws():
    from flyaq.workspace import Workspace

    return Workspace()


def run_cli(*args, cwd=None, timeout=300):
    """Run ``python -m flyaq ARGS`` in a subprocess; returns CompletedProcess (text)."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "flyaq", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


# the fuzzer's CI run stores its table of outcomes here; printed at the end of the test log, passing or not
FUZZ_TABLES = []


def pytest_terminal_summary(terminalreporter):
    for table in FUZZ_TABLES:
        terminalreporter.write_sep("=", "mutation fuzzer (tests/test_fuzz.py)")
        terminalreporter.write_line(table)
