"""The code stays small enough to read: no module of src/flyaq over 600 lines, no function over 100 lines.

Vendored files (src/flyaq/export/vendor/) aside. The modules and functions below already broke the rule when the
test was written (issue 14) and are being split by their own work; each is listed once, and any other module or
function that grows past the limits fails here.
"""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "flyaq"
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 600, 100

KNOWN_EXCEPTIONS = {
    "export/_leaflet.py",  # the map page's HTML and script
}


def _violations():
    found = set()
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel.startswith("export/vendor/"):
            continue
        text = path.read_text(encoding="utf-8")
        if text.count("\n") > MAX_MODULE_LINES:
            found.add(rel)
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) \
                    and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES:
                found.add(f"{rel}::{node.name}")
    return found


def test_no_module_or_function_grows_past_the_limits():
    new = sorted(_violations() - KNOWN_EXCEPTIONS)
    assert not new, f"over {MAX_MODULE_LINES} lines per module / {MAX_FUNCTION_LINES} per function: {new}"


def test_the_planner_and_geometry_keep_the_limits():
    # what issue 14 split: no exception may cover them
    assert not {v for v in KNOWN_EXCEPTIONS if v.startswith(("planning", "geometry", "safety", "models", "resources"))}
    assert not {v for v in _violations() if v.startswith(("planning/", "geometry/", "safety.py", "models/"))}


TESTS = Path(__file__).resolve().parent


def _imports_of_test_code(tree):
    """The top-level module names a test file imports that are test code: another test module, conftest, or a
    helper module still lying in tests/ instead of tests/helpers/."""
    local = {p.stem for p in TESTS.glob("*.py")}
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name.split(".")[0] for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module.split(".")[0])
    return sorted({n for n in names if n in local})


def test_no_test_module_imports_another():
    # shared fixtures live in conftest.py and shared code in tests/helpers/: a test module imported by another
    # runs its tests' module-level setup twice and ties the two files' edits together
    found = {p.name: _imports_of_test_code(ast.parse(p.read_text(encoding="utf-8")))
             for p in sorted(TESTS.glob("test_*.py"))}
    assert not {k: v for k, v in found.items() if v}, found
    assert not [p.name for p in TESTS.glob("*.py") if not p.name.startswith("test_") and p.name != "conftest.py"]


def test_the_import_check_sees_such_imports():
    tree = ast.parse("import os\nfrom test_check import wgs\nimport conftest\nfrom helpers.plans import wgs\n")
    assert _imports_of_test_code(tree) == ["conftest", "test_check"]
