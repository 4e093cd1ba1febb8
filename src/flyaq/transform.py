"""``flyaq transform``: mission -> Divide/Appr/Cover models -> MML2QBL -> minimised QBL, written atomically."""

from __future__ import annotations

import json
import os
import re
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

from .ecoreutil import is_a
from .errors import FlyaqError, ValidationFailed
from .background import can_fork, save_in_background
from .folderswap import StagedFolder, os_error_line, remove_stale
from .models.gcpause import paused_gc
from .planfolder import MANIFEST, is_plan_folder, manifest_for
from .planning import plan_mission, record_plan
from .planning.pieces import dropped_record
from .models.atomic import atomic_write_text
from .simulate.procs import LOCK_NAME as SIMULATE_LOCK  # a plan being flown is not replaced
from .terrain import copy_into_plan, mission_terrain, plan_model_files, use_dem

__all__ = ["TransformResult", "Models", "build_models", "transform", "complete_graph", "default_output_dir", "OUTPUT_FILES"]

OUTPUT_FILES = ("mission.xmi", "mission.qbl.xmi", "divide.xmi", "appr.xmi", "cover.xmi", "trace.xmi")


@dataclass
class TransformResult:
    mission: object
    qbl: object
    plan: object
    out_dir: Path
    files: list
    report: object = None  # what transform's while_writing returned
    times: object = None  # the plan's estimate (flyaq.summary.PlanTimes) as the schedule stage left it



def complete_graph(ws, mission) -> list[str]:
    """Generate the initial and final tasks where the user gave none (Definition 4): the initial task forks to
    every task without a predecessor, every task without a successor joins into the final task."""
    mk = ws.models.create
    tasks = list(mission.graph.tasks)
    has_pred, has_succ = set(), set()
    for dep in mission.graph.dependencies:
        if is_a(dep, "Sequencing"):
            has_succ.add(id(dep.source)); has_pred.add(id(dep.target))
        elif is_a(dep, "Fork"):
            has_succ.add(id(dep.source)); has_pred.update(id(t) for t in dep.targets)
        elif is_a(dep, "Join"):
            has_succ.update(id(s) for s in dep.sources); has_pred.add(id(dep.target))
    added = []
    if not any(is_a(t, "InitialTask") for t in tasks):
        roots = [t for t in tasks if id(t) not in has_pred]
        init = mk("mml", "InitialTask", name=_fresh_name(tasks, "initial"))
        mission.graph.tasks.insert(0, init)
        if len(roots) == 1:
            mission.graph.dependencies.append(mk("mml", "Sequencing", source=init, target=roots[0]))
        elif roots:
            mission.graph.dependencies.append(mk("mml", "Fork", source=init, targets=roots))
        added.append(init.name)
    if not any(is_a(t, "FinalTask") for t in tasks):
        leaves = [t for t in tasks if id(t) not in has_succ]
        final = mk("mml", "FinalTask", name=_fresh_name(tasks, "final"))
        mission.graph.tasks.append(final)
        if len(leaves) == 1:
            mission.graph.dependencies.append(mk("mml", "Sequencing", source=leaves[0], target=final))
        elif leaves:
            mission.graph.dependencies.append(mk("mml", "Join", sources=leaves, target=final))
        added.append(final.name)
    return added


def _fresh_name(tasks, base):
    names = {t.name for t in tasks}
    name, k = base, 1
    while name in names:
        k += 1
        name = f"{base}{k}"
    return name


def default_output_dir(mission_path: Path, mission) -> Path:
    """A folder named after the mission, beside the mission file."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", mission.name or mission_path.stem).strip("._") or "mission"
    return mission_path.parent / f"{safe}-plan"


@dataclass
class Models:
    plan: object
    divide: object
    appr: object
    cover: object
    context: object
    qbl: object
    times: object = None  # flyaq.summary.PlanTimes of qbl, computed once by the schedule stage


# what the one line of the CLI says a stage was doing when memory ran out (MemoryError.flyaq_stage)
STAGE_WORDS = {"load": "loading the mission", "validate": "validating the mission",
               "plan": "planning (Divide, Appr, Cover)", "record": "recording the Divide, Appr and Cover models",
               "rules": "running the MML2QBL rules", "minimise": "minimising the behaviours",
               "schedule": "scheduling the waits",
               "write": "writing the models", "scripts": "generating the scripts",
               "report": "computing the plan table", "wait": "writing the models"}


@contextmanager
def _stage(timings, name):
    """Adds the seconds (wall) the block takes to ``timings[name]`` (``timings`` None: nothing measured); a
    MemoryError leaving the block is marked with the innermost stage it came from."""
    t0 = time.perf_counter()
    try:
        yield
    except MemoryError as exc:
        if getattr(exc, "flyaq_stage", None) is None:
            exc.flyaq_stage = STAGE_WORDS.get(name, name)
        raise
    finally:
        if timings is not None:
            timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0


def build_models(ws, mission, *, algorithms=None, minimised=True, timings=None, recorded=None,
                 terrain=None) -> Models:
    """The in-memory pipeline, without validation or files: complete the graph, run Divide/Appr/Cover and record
    them, run MML2QBL over the mission and those records, minimise each DBS.

    ``timings``: a dict that receives the seconds of each stage (plan, record, rules, minimise).
    ``recorded(plan, divide, appr, cover)``: called once the Divide, Appr and Cover models are made (MML2QBL only
    reads them from then on)."""
    with paused_gc():
        return _build_models(ws, mission, algorithms=algorithms, minimised=minimised, timings=timings,
                             recorded=recorded, terrain=terrain)


def _build_models(ws, mission, *, algorithms, minimised, timings, recorded=None, terrain=None) -> Models:
    from flyaq.engine import TransformationError
    from flyaq.transformations.minimise import minimise
    from flyaq.transformations.mml2qbl import mml2qbl
    from flyaq.transformations.schedule import schedule_waits

    with _stage(timings, "plan"):
        complete_graph(ws, mission)
        plan = plan_mission(ws, mission, algorithms=algorithms, terrain=terrain)
    with _stage(timings, "record"):
        div, appr, cov = record_plan(ws.models, plan)
    if recorded is not None:
        recorded(plan, div, appr, cov)
    with _stage(timings, "rules"):
        try:
            ctx = mml2qbl.run(ws.models, [mission], workspace=ws, graph=plan.graph, divide=div, appr=appr,
                              cover=cov)
        except TransformationError as exc:
            # a rule failing is a defect of flyaq or of an extension, reported as one line naming the rule
            raise FlyaqError(f"transformation failed: {exc}") from None
        qbl = ctx.resolve(mission)
        _check_contained(ctx, qbl)
    if minimised:
        with _stage(timings, "minimise"):
            for dbs in qbl.behaviours:
                minimise(dbs)
    with _stage(timings, "schedule"):
        from .summary import plan_times

        times = plan_times(qbl, mission=mission)  # each DBS walked once: the schedule, then the plan table
        schedule_waits(qbl, mission, times)  # ground waits' take-off times, Hover timeouts (transformations.schedule)
    return Models(plan, div, appr, cov, ctx, qbl, times)


BACKGROUND_SAVE_MIN_ELEMENTS = 20_000  # below this a QBL is saved in a fraction of a second: no process for it


def transform(ws, mission_path, out_dir=None, *, algorithms=None, flavor="pymavlink", scripts=True,
              timings=None, while_writing=None, force=False, dem=None):
    """Validate, plan, transform and write every output model (and the scripts) into ``out_dir``.

    The plan folder is one unit: everything (models, scripts, swarm.json, and the manifest ``flyaq-plan.json``
    last) is written into a complete temporary folder beside ``out_dir``, which then replaces the whole folder in one
    step (:class:`flyaq.folderswap.StagedFolder`): no file of an earlier plan survives, and a kill at any moment
    leaves the old plan or the new one. A non-empty ``out_dir`` that holds no flyaq plan is refused unless
    ``force``.

    ``timings``: a dict that receives the seconds of each stage (load, validate, the stages of
    :func:`build_models`, write, scripts, report, wait). ``while_writing(result)``: called once the models are
    built, while the QBL file is still being written (by a background process for a large plan, see
    :mod:`flyaq.background`); its value is the result's ``report``. The files are in place only when this
    function returns. ``dem``: an elevation model file that replaces the one the mission names."""
    from .validate import validate_mission

    mission_path = Path(mission_path)
    with _stage(timings, "load"):
        mission = ws.load_mission(mission_path)
    with _stage(timings, "validate"):
        problems = validate_mission(ws, use_dem(mission, dem))  # --dem: as if the mission named it
    if problems:
        raise ValidationFailed(problems)
    dem_file, terrain = mission_terrain(mission, mission_path.parent)
    out_dir = Path(out_dir) if out_dir is not None else default_output_dir(mission_path, mission)
    target = _output_folder(out_dir, mission_path, force)
    remove_stale(target)  # temporary folders of killed runs whose watcher was killed too

    ms = ws.models
    jobs, in_background = [], set()  # the forked children writing files, the files they write
    folders = ExitStack()
    staged = None

    def stage_folder():
        nonlocal staged
        if staged is None:
            with _os_errors(out_dir, None):
                staged = folders.enter_context(StagedFolder(target, lock_name=SIMULATE_LOCK))
        return staged.path

    def start_writing(plan, div, appr, cov):
        # the Divide, Appr and Cover files of a large plan are written by a child while MML2QBL runs here; only
        # into an existing parent folder (a plan that fails later leaves nothing behind, not even a folder)
        points = sum(len(leg.cover) for dp in plan.drones.values() for leg in dp.legs)
        if points >= BACKGROUND_SAVE_MIN_ELEMENTS // 4 and target.parent.is_dir() and can_fork():
            tmp = stage_folder()
            jobs.append(save_in_background(ms, [(div, tmp / "divide.xmi"), (appr, tmp / "appr.xmi"),
                                                (cov, tmp / "cover.xmi")]))
            in_background.update(("divide.xmi", "appr.xmi", "cover.xmi"))

    try:
        models = build_models(ws, mission, algorithms=algorithms, timings=timings, recorded=start_writing,
                              terrain=terrain)
        with _stage(timings, "selfcheck"):  # flyaq check's criteria on the models; a large plan's rules run in a
            from .selfcheck import start_self_check  # child while the files are written, the verdict taken at "wait"

            check = start_self_check(ws, mission, models.qbl, models.cover)
            jobs.append(check)
        div, appr, cov, ctx, qbl = models.divide, models.appr, models.cover, models.context, models.qbl
        result = TransformResult(mission, qbl, models.plan, out_dir, [], times=models.times)
        tmp = stage_folder()
        with _os_errors(out_dir, tmp):
            with _stage(timings, "write"):
                copy_into_plan(dem_file, mission, tmp)  # the plan's own elevation model, for flyaq check
                if len(ctx.created) >= BACKGROUND_SAVE_MIN_ELEMENTS and can_fork():
                    jobs.append(save_in_background(ms, [(qbl, tmp / "mission.qbl.xmi")]))
                    in_background.add("mission.qbl.xmi")
                for root, name in ((mission, "mission.xmi"), (qbl, "mission.qbl.xmi"), (div, "divide.xmi"),
                                   (appr, "appr.xmi"), (cov, "cover.xmi")):
                    if name not in in_background:
                        ms.save(root, tmp / name)
                    else:
                        ms.place(root, tmp / name)  # written by a child: the trace's hrefs name that file
                # the trace refers to the elements of mission.xmi and mission.qbl.xmi by relative hrefs
                trace = ctx.trace.to_model(ms, "mml2qbl", mission, qbl)
                ms.save(trace, tmp / "trace.xmi")
            written = list(OUTPUT_FILES)
            if scripts:
                with _stage(timings, "scripts"):
                    written += _generate(qbl, tmp, flavor)
            if while_writing is not None:
                with _stage(timings, "report"):
                    result.report = while_writing(result)
            with _stage(timings, "wait"):
                for job in jobs:
                    job.wait()
            if timings is not None and check.seconds is not None:
                timings["selfcheck-child"] = check.seconds  # the rules' time on the other core
            # last: a folder with a manifest is a complete plan
            record = {**manifest_for(tmp, plan_model_files(dem_file)), **dropped_record(models.plan)}
            atomic_write_text(tmp / MANIFEST, json.dumps(record, indent=2, sort_keys=True) + "\n")
            written.append(MANIFEST)
            staged.commit()
    finally:
        for job in jobs:
            job.cancel()  # before the temporary folder goes: no child writes into it any more
        folders.close()
    result.files = [out_dir / n for n in written]
    return result


def _output_folder(out_dir: Path, mission_path: Path, force: bool) -> Path:
    """The folder a plan replaces (symbolic links resolved), after the checks that need no plan: not a dangling
    link, not a file, under folders (not files), not holding the input mission, and a flyaq plan, empty or
    ``force``."""
    with _os_errors(out_dir, None):
        if out_dir.is_symlink() and not out_dir.exists():
            raise FlyaqError(f"{out_dir}: is a symbolic link to {os.readlink(out_dir)}, which does not exist")
        if out_dir.exists() and not out_dir.is_dir():
            raise FlyaqError(f"{out_dir}: exists and is not a folder")
        target = Path(os.path.realpath(out_dir))
        for up in target.parents:
            if os.path.lexists(up):
                if not up.is_dir():
                    raise FlyaqError(f"{up}: is not a folder, so {out_dir} cannot be made in it")
                break
        mission = Path(os.path.realpath(mission_path))
        if mission == target or target in mission.parents:
            raise FlyaqError(f"{out_dir}: holds the input mission {mission_path}: the new plan would overwrite the "
                             f"input mission; choose another -o folder")
        if target.is_dir() and not force and not is_plan_folder(target) and any(target.iterdir()):
            raise FlyaqError(f"{out_dir}: is not empty and holds no flyaq plan; use --force to replace it and "
                             f"everything in it")
    return target


@contextmanager
def _os_errors(out_dir: Path, staged):
    """An OSError of the write or swap phase (a read-only or full file system...) becomes one line naming the path
    and the reason; nothing has been replaced then."""
    try:
        yield
    except OSError as exc:
        raise FlyaqError(os_error_line(exc, out_dir, staged)) from None


def _generate(qbl, tmp: Path, flavor: str) -> list[str]:
    from .generate import generate

    paths = generate(qbl, tmp, flavor=flavor)
    return [str(Path(p).resolve().relative_to(tmp.resolve())) for p in paths]


def _check_contained(ctx, root):
    """Every element a rule created hangs under ``root`` (walking up containers, memoised: linear time)."""
    placed = {id(root): True}

    def is_placed(obj):
        chain = []
        while id(obj) not in placed:
            chain.append(obj)
            obj = obj._container  # eContainer(), without a method call per element of a large model
            if obj is None:
                break
        verdict = obj is not None and placed[id(obj)]
        for o in chain:
            placed[id(o)] = verdict
        return verdict

    orphans = [o for o in ctx.created if id(o) not in placed and not is_placed(o)]
    if orphans:
        raise FlyaqError(f"internal error: {len(orphans)} QBL element(s) were created but not placed in the model "
                         f"(first: {orphans[0].eClass.name})")
