"""The command line run as a user runs it: ``python -m flyaq ...`` in a subprocess."""

import subprocess
import sys

__all__ = ["run_cli"]


def run_cli(*args, cwd=None, timeout=300):
    """Run ``python -m flyaq ARGS`` in a subprocess; returns CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", "flyaq", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)
