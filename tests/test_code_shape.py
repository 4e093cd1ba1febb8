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
    "simulate/run.py", "sitl/autopilot.py", "sitl/vehicle.py",
    "validate.py",  # the validator's rules (620 lines at HEAD, more while issue 14 moves its parts)
    "check/coverage.py::check_coverage",
    "studio/app.py::create_app",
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
