import sys
from pathlib import Path

import pytest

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
