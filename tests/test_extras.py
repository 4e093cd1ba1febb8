"""The test extras install what the suite imports and nothing that changes numpy's major version: the peer solvers
of the benchmarks (extremitypathfinder pins numpy<2) are the bench extra's, and no test module imports them."""

import ast
import tomllib
from pathlib import Path

from helpers import REPO

BENCH_ONLY = {"extremitypathfinder"}  # pins numpy<2: the suite must run on the numpy users get


def _extras():
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    names = {}
    for extra, reqs in project["optional-dependencies"].items():
        names[extra] = {r.split(";")[0].split("[")[0].split("=")[0].split(">")[0].split("<")[0].strip().lower()
                        for r in reqs}
    return names


def test_bench_only_packages_are_in_the_bench_extra_not_the_test_extra():
    extras = _extras()
    assert BENCH_ONLY <= extras["bench"]
    assert not BENCH_ONLY & extras["test"]


def test_no_test_imports_a_bench_only_package():
    found = {}
    for path in sorted(Path(__file__).resolve().parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            hit = {m.split(".")[0] for m in mods} & BENCH_ONLY
            if hit:
                found[path.name] = sorted(hit)
    assert not found, found
