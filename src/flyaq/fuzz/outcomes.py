"""The outcome of one fuzzed variant, from the facts its run gathered, and the table of outcomes by mutation class.

Outcomes, worst first; the first six kinds of bug fail the CI run:

- ``timeout``: the variant did not finish within its time limit (a bug: cost must be bounded by the input cap);
- ``crashed``: the process died (a signal, the memory limit) without a word (a bug);
- ``traceback``: an exception escaped a command, or a traceback was printed (a bug);
- ``hostile string active``: a model string ran, created a file, broke out of a literal or reached the terminal;
- ``files outside plan``: a command wrote outside the plan folder, or a refused command left files (a bug);
- ``corrupt output``: an output file that does not parse (a bug);
- ``check found violations``: transform exited 0 but ``flyaq check`` did not call the plan safe (a bug);
- ``bad exit status``: an exit status other than 0, 1 (check only) and 2 (a bug);
- ``garbled error``: exit 2 without one ``error: ...`` line per problem (a bug);
- ``valid plan, check safe`` / ``valid plan, a derived command refused`` / ``refused exit 2 (one error line)``.

>>> classify({"steps": [{"cmd": "transform", "code": 2, "stderr": "error: x\\n", "tb": None}]})[0]
'refused exit 2 (one error line)'
"""

from __future__ import annotations

import re
from collections import Counter

__all__ = ["BUGS", "OK", "OUTCOMES", "classify", "format_table", "is_bug"]

BUGS = ("timeout", "crashed", "traceback", "hostile string active", "files outside plan", "corrupt output",
        "check found violations", "bad exit status", "garbled error")
OK = ("valid plan, check safe", "valid plan, a derived command refused", "refused exit 2 (one error line)")
OUTCOMES = BUGS + OK
_SHORT = {"valid plan, check safe": "safe", "valid plan, a derived command refused": "derived refused",
          "refused exit 2 (one error line)": "refused", "hostile string active": "hostile active",
          "files outside plan": "outside plan", "check found violations": "check violations",
          "corrupt output": "corrupt", "bad exit status": "bad exit", "garbled error": "garbled"}
_SUMMARY_LINE = re.compile(r"^\d+ problem\(s\); nothing written\.$")


def is_bug(outcome: str) -> bool:
    return outcome in BUGS


def _garbled(stderr: str) -> str | None:
    """Why an exit-2 message is not one ``error: ...`` line per problem, or None when it is."""
    lines = stderr.rstrip("\n").split("\n") if stderr.strip() else []
    if not lines:
        return "exit 2 with nothing on stderr"
    for line in lines:
        if not (line.startswith("error: ") or _SUMMARY_LINE.match(line)):
            return f"stray line on stderr: {line[:100]!r}"
    if any(len(line) > 2000 for line in lines):
        return f"error line of {max(map(len, lines))} characters"
    return None


def classify(facts: dict) -> tuple[str, str]:
    """(outcome, one line of detail) of a variant's facts: ``steps`` (cmd, code, stderr, tb), and when found
    ``timeout``, ``crashed``, ``hostile``, ``outside``, ``corrupt`` (lists of findings)."""
    if facts.get("timeout"):
        return "timeout", facts["timeout"]
    if facts.get("crashed"):
        return "crashed", facts["crashed"]
    steps = facts.get("steps", [])
    for s in steps:
        if s.get("tb"):
            return "traceback", f"{s['cmd']}: {s['tb'].strip().splitlines()[-1][:160]}"
        if "Traceback (most recent call last)" in (s.get("stderr") or ""):
            return "traceback", f"{s['cmd']}: a traceback on stderr"
    for key, outcome in (("hostile", "hostile string active"), ("outside", "files outside plan"),
                         ("corrupt", "corrupt output")):
        if facts.get(key):
            return outcome, "; ".join(facts[key])[:300]
    by_cmd = {s["cmd"]: s for s in steps}
    transform = by_cmd.get("transform")
    check = by_cmd.get("check")
    if transform is not None and transform["code"] == 0 and check is not None and check["code"] != 0:
        first = (check.get("stdout") or check.get("stderr") or "").strip().splitlines()[-1:] or [""]
        return "check found violations", f"check exit {check['code']}: {first[0][:160]}"
    for s in steps:
        allowed = (0, 1, 2) if s["cmd"] == "check" else (0, 2)
        if s["code"] not in allowed:
            return "bad exit status", f"{s['cmd']} exit {s['code']}"
        if s["code"] == 2:
            why = _garbled(s.get("stderr") or "")
            if why:
                return "garbled error", f"{s['cmd']}: {why}"
    if transform is not None and transform["code"] == 0:
        refused = [s for s in steps if s["code"] != 0]
        if refused:
            first = refused[0]
            return "valid plan, a derived command refused", \
                f"{first['cmd']}: {(first.get('stderr') or '').strip().splitlines()[0][:160]}"
        return "valid plan, check safe", ""
    last = next((s for s in reversed(steps) if s["code"] == 2), None)
    line = (last.get("stderr") or "").strip().splitlines()[0][:160] if last else ""
    return "refused exit 2 (one error line)", line


def format_table(rows: list[tuple[str, str]], title: str = "") -> str:
    """A plain-text table: one row per mutation class, one column per outcome seen, and the totals.

    ``rows`` holds (mutation class, outcome) pairs, one per variant."""
    counts = Counter(rows)
    kinds = sorted({k for k, _ in rows})
    seen = [o for o in OUTCOMES if any(o == out for _, out in rows)]
    heads = ["mutation class"] + [_SHORT.get(o, o) for o in seen] + ["variants"]
    body = [[k] + [str(counts[(k, o)] or "") for o in seen] + [str(sum(counts[(k, o)] for o in seen))]
            for k in kinds]
    body.append(["total"] + [str(sum(counts[(k, o)] for k in kinds)) for o in seen] + [str(len(rows))])
    widths = [max(len(r[i]) for r in [heads] + body) for i in range(len(heads))]

    def line(cells):
        return "| " + " | ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in
                                 enumerate(zip(cells, widths))) + " |"

    out = [title] if title else []
    out += [line(heads), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(r) for r in body]
    return "\n".join(out)
