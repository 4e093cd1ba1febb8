"""Shared helpers of the test suite (no tests here): paths, mission and plan builders, CLI runners, readers of a
run's files. Test modules import from here (``from helpers.missions import Builder``), never from each other:
``tests/`` is on sys.path (pytest's rootdir-based import, and tests/conftest.py makes sure of it)."""

from pathlib import Path

__all__ = ["REPO", "EXAMPLES", "SOLAR"]

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
SOLAR = EXAMPLES / "extensions" / "solar"
