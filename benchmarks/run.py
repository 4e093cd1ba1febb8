"""Run the benchmarks and print their tables: ``python benchmarks/run.py [geometry] [transform] [generate] [sitl]
[simulate] [properties] [studio] [flight] [makespan] [pieces] [terrain] [inflight] [entry]`` (all of them when none
is named). Each benchmark also runs on its own: ``python benchmarks/<name>.py``."""

import importlib
import inspect
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

ALL = ["geometry", "transform", "generate", "sitl", "simulate", "properties", "studio", "flight", "makespan", "pieces",
       "terrain", "inflight", "entry"]


def main(argv):
    names = [a for a in argv if not a.startswith("-")] or ALL
    unknown = sorted(set(names) - set(ALL))
    if unknown:
        print(f"error: unknown benchmark(s) {', '.join(unknown)}; known: {', '.join(ALL)}", file=sys.stderr)
        return 2
    for name in names:
        print(f"\n=== {name} " + "=" * (70 - len(name)))
        t0 = time.perf_counter()
        fn = importlib.import_module(name).main
        # benchmarks that parse a command line get an empty one (not run.py's)
        fn([]) if "argv" in inspect.signature(fn).parameters else fn()
        print(f"({name}: {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
