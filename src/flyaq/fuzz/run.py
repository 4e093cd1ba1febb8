"""The fuzzer's runner: make variants of the bundled examples, run the real CLI on each in a forked child with a
time and memory limit, gather the facts, classify the outcome.

Each variant runs in its own folder ``vNNNN/`` of a temporary root: ``work/mission.xmi`` (the mutated file),
``work/plan/`` (the only place commands may write), ``canary/`` (where hostile strings aim) and ``cwd/`` (the
working directory, so that a relative write shows up). For a transform that exits 0 the child also runs ``flyaq
check``, ``map --png``, ``timeline``, ``export`` in all four formats and ``generate --flavor dronekit``, then looks
for evidence that a hostile string became active (files, markers, scripts, terminal, Chromium).

Variant ``i`` of seed ``s`` depends on ``(s, i)`` only, so any one of them can be rerun alone (``--only i``).

>>> make_variant(1, 0).kind in CLASSES
True
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import random
import resource
import select
import shutil
import signal
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from .inert import browser_findings, listing, output_findings, script_findings, terminal_findings
from .mutate import CLASSES, mutate
from .outcomes import classify, is_bug

__all__ = ["BASES", "SLOW_CLASSES", "Variant", "Result", "Report", "make_variant", "variant_kind", "run_fuzz",
           "run_variants", "examples_dir"]

# (name, mission file, extension folders), relative to the bundled examples
BASES = (
    ("public_event", "public_event/mission.xmi", ()),
    ("search_then_sweep", "search_then_sweep/mission.xmi", ()),
    ("volume_inspection", "volume_inspection/mission.xmi", ()),
    ("solar", "extensions/solar/mission.xmi", ("extensions/solar",)),
)
EXPORT_FORMATS = ("plan", "waypoints", "geojson", "kml")
SLOW_CLASSES = ("huge-list",)  # mutation classes whose variants are started first (see run_fuzz)
# what one command's output may keep in the facts sent back to the parent
_KEEP_CHARS = 4000


def examples_dir() -> Path:
    import flyaq.examples

    return Path(flyaq.examples.__file__).parent


@dataclass(frozen=True)
class Variant:
    seed: int
    index: int
    base: str
    kind: str
    description: str
    data: bytes = field(repr=False)
    planted: tuple = ()
    extensions: tuple = ()


@dataclass
class Result:
    variant: Variant
    outcome: str
    detail: str
    seconds: float
    note: str = ""
    reproducer: str = ""
    steps: str = ""  # the seconds of each command

    @property
    def bug(self) -> bool:
        return is_bug(self.outcome)


@dataclass
class Report:
    seed: int
    results: list
    not_run: int
    seconds: float

    @property
    def bugs(self):
        return [r for r in self.results if r.bug]

    def rows(self):
        return [(r.variant.kind, r.outcome) for r in self.results]


def variant_kind(seed: int, index: int) -> str:
    """The mutation class of variant ``index`` of ``seed``: the classes in turn."""
    return CLASSES[(seed + index) % len(CLASSES)]


def make_variant(seed: int, index: int) -> Variant:
    """Variant ``index`` of ``seed``: the mutation classes in turn (every class in any 10 consecutive variants), a
    base example and the operator's choices from a generator seeded by (seed, index)."""
    rng = random.Random(f"flyaq-fuzz:{seed}:{index}")
    kind = variant_kind(seed, index)
    name, rel, exts = rng.choice(BASES)
    base = examples_dir() / rel
    data, change = mutate(base.read_bytes(), kind, rng)
    return Variant(seed, index, name, kind, change.description, data, change.planted,
                   tuple(str(examples_dir() / e) for e in exts))


# -- in the child -----------------------------------------------------------------------------------------------

def _run_cli(args) -> dict:
    """Run ``flyaq ARGS`` in this process as the console script would; its exit status, output and any exception
    that escaped (the CLI must turn every problem into a message)."""
    from ..cli import main

    out, err = io.StringIO(), io.StringIO()
    tb = None
    code = None
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main([str(a) for a in args])
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:  # noqa: B902 - every escape is the finding, MemoryError and RecursionError included
            tb = traceback.format_exc()
    return {"cmd": str(args[0]), "code": code, "stdout": out.getvalue(), "stderr": err.getvalue(), "tb": tb,
            "seconds": round(time.perf_counter() - t0, 3)}


def _generate_takes_extensions() -> bool:
    from ..cli import cli

    cmd = cli.commands.get("generate")
    return cmd is not None and any(p.name == "extensions" for p in cmd.params)


def _pipeline(variant: Variant, vroot: Path, emit) -> None:
    work, canary, cwd = vroot / "work", vroot / "canary", vroot / "cwd"
    for d in (work, canary, cwd):
        d.mkdir(parents=True)
    (canary / "secret.txt").write_text("FZSECRET\n")
    mission, plan = work / "mission.xmi", work / "plan"
    mission.write_bytes(variant.data.replace(b"@CANARY@", str(canary).encode()))
    planted = tuple(s.replace("@CANARY@", str(canary)) for s in variant.planted)
    ext = [a for e in variant.extensions for a in ("--extension", e)]
    before = listing(vroot)
    os.chdir(cwd)
    steps, facts = [], {"hostile": [], "outside": [], "corrupt": []}
    steps.append(_run_cli(["validate", mission, *ext]))
    steps.append(_run_cli(["transform", mission, "-o", plan, *ext]))
    if steps[-1]["code"] == 0:
        facts["hostile"] += script_findings(plan)
        steps.append(_run_cli(["check", plan, *ext]))
        steps.append(_run_cli(["map", plan, "--png", plan / "map.png", *ext]))
        steps.append(_run_cli(["timeline", plan, *ext]))
        for fmt in EXPORT_FORMATS:
            steps.append(_run_cli(["export", plan, "--format", fmt, *ext]))
        if not ext or _generate_takes_extensions():
            steps.append(_run_cli(["generate", plan, "--flavor", "dronekit", *ext]))
            facts["hostile"] += script_findings(plan)
        evaluated, broken = output_findings(plan)
        facts["hostile"] += evaluated
        facts["corrupt"] += broken
    os.chdir(vroot)
    written = sorted(listing(vroot) - before)
    allowed = "work/plan" if steps[1]["code"] == 0 else None
    for p in written:
        if p.startswith("canary/"):
            facts["hostile"].append(f"created {p} (a hostile string acted)")
        elif allowed is None or not (p == allowed or p.startswith(allowed + "/")):
            what = "written outside the plan folder" if allowed else "left by a refused transform"
            facts["outside"].append(f"{p} {what}")
    for s in steps:
        facts["hostile"] += [f"{s['cmd']}: {f}" for f in terminal_findings(s["stdout"] + s["stderr"], planted)]
        for key in ("stdout", "stderr"):
            s[key] = s[key][:_KEEP_CHARS]
    facts["steps"] = steps
    emit({"phase": "pipeline", "facts": facts})
    if planted and steps[1]["code"] == 0 and (plan / "map.html").is_file():
        found, note = browser_findings(plan / "map.html", vroot / "browser")
        emit({"phase": "browser", "hostile": found, "note": note})


def _child(variant: Variant, vroot: Path, fd: int, memory_limit: int) -> None:
    def emit(obj):
        data = (json.dumps(obj) + "\n").encode()
        while data:
            data = data[os.write(fd, data):]

    try:
        os.setpgid(0, 0)
        if memory_limit:
            soft = _vm_size() + memory_limit
            resource.setrlimit(resource.RLIMIT_AS, (soft, resource.getrlimit(resource.RLIMIT_AS)[1]))
        _pipeline(variant, vroot, emit)
    except BaseException:  # noqa: B902 - the harness itself failed: say so instead of dying silently
        emit({"phase": "harness", "error": traceback.format_exc()[-2000:]})
    finally:
        os._exit(0)


def _vm_size() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


# -- in the parent ----------------------------------------------------------------------------------------------

def _prewarm() -> None:
    """Import what every command needs once, so that each forked child starts at once."""
    import importlib

    os.environ.setdefault("MPLBACKEND", "Agg")
    from ..cli import cli

    for name in ("check", "transform", "validate", "export.mapview", "export.staticmap", "export.timeline",
                 "generate"):
        importlib.import_module(f"flyaq.{name}")
    cli.list_commands(None)


@dataclass
class _Running:
    variant: Variant
    pid: int
    fd: int
    started: float
    deadline: float
    buf: bytes = b""
    facts: dict | None = None
    note: str = ""
    harness: str = ""
    timeout: float = 30.0
    eof: bool = False
    timed_out: str = ""


def _read(run: _Running) -> bool:
    """Read what the child wrote (one JSON object a line); True at end of file."""
    chunk = os.read(run.fd, 1 << 20)
    if not chunk:
        run.eof = True
        return True
    run.buf += chunk
    *lines, run.buf = run.buf.split(b"\n")
    for line in lines:
        msg = json.loads(line)
        if msg["phase"] == "pipeline":
            run.facts = msg["facts"]
            run.deadline = time.monotonic() + run.timeout
        elif msg["phase"] == "browser":
            run.facts["hostile"] += msg["hostile"]
            run.note = msg["note"]
        else:
            run.harness = msg["error"]
    return False


def _reap(run: _Running) -> Result:
    os.close(run.fd)
    if not run.eof:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(run.pid, signal.SIGKILL)
    _, status = os.waitpid(run.pid, 0)
    return _finish(run, status)


def _finish(run: _Running, status: int | None) -> Result:
    facts = run.facts or {}
    if run.timed_out:
        facts = dict(facts, timeout=run.timed_out)
    elif run.harness:
        facts = {"crashed": "harness error: " + run.harness.strip().splitlines()[-1]}
    elif run.facts is None:
        why = (f"killed by signal {os.WTERMSIG(status)}" if status is not None and os.WIFSIGNALED(status)
               else f"exit status {os.waitstatus_to_exitcode(status) if status is not None else '?'}")
        facts = {"crashed": f"child died before reporting ({why})"}
    outcome, detail = classify(facts)
    steps = " ".join(f"{s['cmd']} {s.get('seconds', 0):.1f}" for s in facts.get("steps", ()))
    return Result(run.variant, outcome, detail, time.monotonic() - run.started, run.note, steps=steps)


def _keep(result: Result, keep: Path) -> None:
    keep.mkdir(parents=True, exist_ok=True)
    canary = keep / "canary"
    canary.mkdir(exist_ok=True)
    (canary / "secret.txt").write_text("FZSECRET\n")
    v = result.variant
    path = keep / f"seed{v.seed}-{v.index:04d}-{v.kind}.xmi"
    path.write_bytes(v.data.replace(b"@CANARY@", str(canary.resolve()).encode()))
    result.reproducer = str(path)


def run_fuzz(seed=1, variants=40, time_limit=120.0, jobs=None, variant_timeout=30.0, memory_limit=3 << 30,
             keep=None, only=None, progress=None) -> Report:
    """Run ``variants`` variants of ``seed`` (or only the indices in ``only``), ``jobs`` at a time; no variant
    starts after ``time_limit`` seconds; each is killed after ``variant_timeout`` seconds (its browser check gets
    as long again). Bugs' mutated files are saved under ``keep``."""
    indices = list(only) if only is not None else list(range(variants))
    # the size class first (longest first, as a scheduler of jobs on few cores does): its variants take ten times
    # the others', and started last they would run alone after the small ones; results are sorted by index
    indices.sort(key=lambda i: variant_kind(seed, i) not in SLOW_CLASSES)
    return run_variants(seed, (make_variant(seed, i) for i in indices), len(indices), time_limit, jobs,
                        variant_timeout, memory_limit, keep, progress)


def run_variants(seed, variants, count, time_limit=120.0, jobs=None, variant_timeout=30.0, memory_limit=3 << 30,
                 keep=None, progress=None) -> Report:
    """Run the ``count`` variants the iterable ``variants`` yields (made lazily: a huge-list variant is tens of
    MB), as :func:`run_fuzz` does."""
    jobs = jobs or min(2, os.cpu_count() or 1)
    _prewarm()
    pending = iter(variants)
    root = Path(tempfile.mkdtemp(prefix="flyaq-fuzz-"))
    start = time.monotonic()
    running: dict[int, _Running] = {}
    results = []
    try:
        while count or running:
            while count and len(running) < jobs and time.monotonic() - start < time_limit:
                v = next(pending)
                count -= 1
                r_fd, w_fd = os.pipe()
                pid = os.fork()
                if pid == 0:
                    os.close(r_fd)
                    _child(v, root / f"v{v.index:04d}", w_fd, memory_limit)
                os.close(w_fd)
                with contextlib.suppress(OSError):
                    os.setpgid(pid, pid)
                now = time.monotonic()
                running[r_fd] = _Running(v, pid, r_fd, now, now + variant_timeout, timeout=variant_timeout)
            if not running:
                break
            ready, _, _ = select.select(list(running), [], [], 0.2)
            for fd in ready:
                if _read(running[fd]):
                    run = running.pop(fd)
                    results.append(_done(_reap(run), keep, progress))
            now = time.monotonic()
            for fd, run in list(running.items()):
                if now <= run.deadline:
                    continue
                # the parent may have been busy making a large variant: take what the child wrote meanwhile
                while select.select([fd], [], [], 0)[0]:
                    if _read(run):
                        break
                else:
                    with contextlib.suppress(ProcessLookupError):
                        os.killpg(run.pid, signal.SIGKILL)
                del running[fd]
                if run.facts is None and not run.eof:
                    run.timed_out = f"no result after {variant_timeout:g} s"
                elif not run.eof:  # the plan's commands finished; only the browser check overran
                    run.note = "chromium check overran"
                results.append(_done(_reap(run), keep, progress))
    finally:
        for fd, run in running.items():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(run.pid, signal.SIGKILL)
        leftovers = sorted(p.name for p in root.iterdir() if not p.name.startswith("v"))
        shutil.rmtree(root, ignore_errors=True)
    for r in results:  # a relative name climbing out of every variant folder lands in the shared root
        if leftovers and any("../" in s for s in r.variant.planted) and not r.bug:
            r.outcome, r.detail = "files outside plan", f"{', '.join(leftovers)} written into the fuzzer's root"
    results.sort(key=lambda r: r.variant.index)
    return Report(seed, results, count, time.monotonic() - start)


def _done(result: Result, keep, progress) -> Result:
    if keep is not None and result.bug:
        _keep(result, Path(keep))
    if progress is not None:
        progress(result)
    return result
