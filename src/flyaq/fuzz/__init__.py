"""A mutation fuzzer for flyaq: mutated copies of the bundled examples (elements deleted, duplicated, retyped;
extreme numbers; broken references; hostile strings; deep nesting; huge lists; DOCTYPEs; garbage) run through the
real command line, each in a forked child with a time and memory limit.

A run passes when no variant ends in a traceback, a timeout, a crash, a hostile string that acted (a file created,
a script run in Chromium, a broken-out literal, an escape on the terminal), a file outside the plan folder, an
output that does not parse, or a plan that transform wrote and ``flyaq check`` refuses.

>>> from flyaq.fuzz import run_fuzz                      # doctest: +SKIP
>>> report = run_fuzz(seed=1, variants=40, time_limit=60)  # doctest: +SKIP
>>> report.bugs                                           # doctest: +SKIP
[]

Command line: ``python -m flyaq.fuzz --seed 1 --variants 40 --time-limit 120 --keep DIR``.
"""

from .outcomes import BUGS, OUTCOMES, classify, format_table
from .run import Report, Result, make_variant, run_fuzz

__all__ = ["BUGS", "OUTCOMES", "Report", "Result", "classify", "format_table", "make_variant", "run_fuzz",
           "report_text"]


def report_text(report: Report) -> str:
    """The run's table of outcomes by mutation class, then one line per bug with its reproducer."""
    title = (f"flyaq fuzz: seed {report.seed}, {len(report.results)} variants in {report.seconds:.0f} s"
             + (f" ({report.not_run} not run: time limit)" if report.not_run else ""))
    lines = [format_table(report.rows(), title)]
    bugs = report.bugs
    lines.append(f"{len(bugs)} bug(s)" + (":" if bugs else ""))
    for r in bugs:
        v = r.variant
        lines.append(f"  [{r.outcome}] #{v.index} {v.base} {v.kind}: {v.description}")
        lines.append(f"      {r.detail}" + (f"  (reproducer: {r.reproducer})" if r.reproducer else ""))
    return "\n".join(lines)
