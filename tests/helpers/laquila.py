"""The L'Aquila camera survey (examples/laquila/) transformed once per run, with its scripts, for every test module
that reads it (test_laquila, test_plan_clients): read it only; a test that writes into a plan copies it first."""

from __future__ import annotations

from . import EXAMPLES
from .cli import run_cli
from .shared import made_once, shared_root

__all__ = ["LAQUILA", "laquila_plan"]

LAQUILA = EXAMPLES / "laquila"


def laquila_plan(tmp_path_factory):
    """The plan folder of examples/laquila/mission.xmi (scripts included), made by one process of the run with
    ``flyaq transform`` in a process of its own, as a user runs it."""
    def make(folder):
        r = run_cli("transform", LAQUILA / "mission.xmi", "-o", folder / "plan")
        assert r.returncode == 0, r.stderr
        return folder / "plan"

    return made_once(shared_root(tmp_path_factory, "laquila"), "plan", make)
