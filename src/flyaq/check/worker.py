"""``python -m flyaq.check.worker``: run the checker's rules on a pickled plan (stdin) and pickle the result
(stdout): the planner's self-check on the second core, in a process of its own.

A forked child would share the planner's pages copy-on-write, and every page the planner touches while the child
checks (writing the files, the plan table) would then exist twice: +250 to +280 MiB at the peak of a 100-drone
transform (1101-1129 MiB instead of 831-866 MiB without a self-check). This process holds only the plan's plain data
(:meth:`flyaq.check.plan.Plan.__getstate__`: no model). Its exit status is 0 with a result, 1 if the rules raised
(the one line on stderr).

>>> # subprocess.run([sys.executable, "-m", "flyaq.check.worker"], stdin=plan_file, capture_output=True)
"""

from __future__ import annotations

import pickle
import sys
import time

__all__ = ["main"]


def main() -> int:
    plan = pickle.load(sys.stdin.buffer)  # noqa: S301 - the planner's own bytes, through a private pipe
    from .checker import analyse_plan

    t0 = time.perf_counter()
    try:
        res = analyse_plan(plan)
    except Exception as exc:  # noqa: BLE001 - any failure is the parent's one-line error
        sys.stderr.write(f"{type(exc).__name__}: {exc}"[:2000])
        return 1
    sys.stdout.buffer.write(pickle.dumps((res, time.perf_counter() - t0), protocol=pickle.HIGHEST_PROTOCOL))
    return 0


if __name__ == "__main__":
    sys.exit(main())
