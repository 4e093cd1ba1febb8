"""The property tests at depth: every hypothesis property of the suite with 500 examples (the suite runs 100).

``python benchmarks/properties.py`` (or ``python benchmarks/run.py properties``) prints one row per test module:
the properties it holds, how many passed, and the seconds it took. The suite's own run stays at the ``ci``
profile so that it fits its time budget; this is where the deeper search runs.
"""

import os
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def property_modules():
    """Test modules that use hypothesis, in name order."""
    return sorted(p for p in (REPO / "tests").glob("test_*.py") if "from hypothesis" in p.read_text())


def main(argv=()):
    env = dict(os.environ, HYPOTHESIS_PROFILE="deep")
    rows, failed = [], 0
    for path in property_modules():
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(path)],
                           cwd=REPO, env=env, capture_output=True, text=True)
        seconds = time.perf_counter() - t0
        tail = (r.stdout.strip().splitlines() or [""])[-1]
        passed = int(m.group(1)) if (m := re.search(r"(\d+) passed", tail)) else 0
        bad = int(m.group(1)) if (m := re.search(r"(\d+) failed", tail)) else 0
        failed += bad or (r.returncode != 0)
        rows.append((path.name, passed, bad, seconds))
    print(f"{'module (profile deep: 500 examples per property)':50} | passed | failed | time (s)")
    print("-" * 80)
    for name, passed, bad, seconds in rows:
        print(f"{name:50} | {passed:6} | {bad:6} | {seconds:8.1f}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
