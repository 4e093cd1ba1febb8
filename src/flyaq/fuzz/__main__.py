"""``python -m flyaq.fuzz``: run the mutation fuzzer and print its table; exit 1 when it found a bug."""

from __future__ import annotations

import argparse
import sys

from . import report_text, run_fuzz


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m flyaq.fuzz", description=__doc__)
    p.add_argument("--seed", type=int, default=1, help="variants depend on (seed, index) only")
    p.add_argument("--variants", type=int, default=40)
    p.add_argument("--time-limit", type=float, default=120.0, help="no variant starts after this many seconds")
    p.add_argument("--variant-timeout", type=float, default=30.0, help="a variant still running then is a bug")
    p.add_argument("--jobs", type=int, default=None, help="variants at a time (default: 2, or 1 on one core)")
    p.add_argument("--memory-limit", type=float, default=3.0, help="GiB of address space per variant (0: none)")
    p.add_argument("--keep", help="folder for the mutated files of the variants that found a bug")
    p.add_argument("--only", type=int, action="append", help="run only this variant index (repeatable)")
    p.add_argument("-v", "--verbose", action="store_true", help="one line per variant as it ends")
    a = p.parse_args(argv)

    def progress(r):
        print(f"#{r.variant.index:<4} {r.variant.base:<18} {r.variant.kind:<16} {r.outcome:<34} "
              f"{r.seconds:5.1f}s  {r.variant.description[:70]}", file=sys.stderr, flush=True)

    report = run_fuzz(seed=a.seed, variants=a.variants, time_limit=a.time_limit, jobs=a.jobs,
                      variant_timeout=a.variant_timeout, memory_limit=int(a.memory_limit * (1 << 30)),
                      keep=a.keep, only=a.only, progress=progress if a.verbose else None)
    print(report_text(report))
    return 1 if report.bugs else 0


if __name__ == "__main__":
    sys.exit(main())
