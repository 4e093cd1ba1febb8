"""Plans whose photos are taken in flight, made from today's plans (issue 16 item 2): every GoTo that carries an
instant photo action becomes fluid (the QBL of photos in flight: a fluid GoTo to the photo point with the photo as
its action), the manifest is rewritten for the changed QBL and the scripts are generated from it, as
``flyaq generate`` does. Until the planner writes such plans itself, the flying side is built and tested on these.

>>> fluid_photos(plan_folder, flavor="dronekit")   # doctest: +SKIP
12
"""

from __future__ import annotations

import json

__all__ = ["fluid_photos", "grid_plan"]


def _photo(t) -> bool:
    a = t.action
    if a is None or t.operation is None or t.operation.eClass.name != "GoTo":
        return False
    cmds = {int(c.command) for c in a.commands if c.eClass.name == "MavCommand"}
    return bool(cmds & {203, 2000}) or (not cmds and str(a.name).strip().lower() in ("photo", "takephoto"))


def fluid_photos(folder, *, flavor="pymavlink", ws=None, fluid=True) -> int:
    """Make every photo GoTo of the plan in ``folder`` fluid (``fluid=False``: stopping, photos taken hovering),
    regenerate its scripts; the number changed."""
    from flyaq import planfolder
    from flyaq.generate import generate_dir
    from flyaq.workspace import Workspace

    ws = ws or Workspace()
    folder, _, qbl = planfolder.load_plan_models(ws, folder)
    changed = 0
    for dbs in qbl.behaviours:
        for t in dbs.transitions:
            if _photo(t) and bool(t.fluid) != fluid:
                t.fluid = fluid
                changed += 1
    ws.models.save(qbl, folder / "mission.qbl.xmi")
    (folder / planfolder.MANIFEST).write_text(json.dumps(planfolder.manifest_for(folder)), encoding="utf-8")
    generate_dir(folder, flavor=flavor)
    return changed


def grid_plan(folder):
    """A transformed plan (``folder/plan``, no scripts) of one drone over a 40 x 30 m PhotoGridTask on a 10 m grid
    at 12 m: three lanes of four photos, two turns, at the model's 5 m/s (helpers.missions.Builder)."""
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    from .missions import Builder

    ws = Workspace()
    b = Builder(ws, "grid")
    d1 = b.drone("d1", -15.0, -15.0)
    grid = ws.models.package("monitoring").getEClassifier("PhotoGridTask")(name="grid", gridSize=10.0, altitude=12.0)
    grid.zone = b.rect(0.0, 0.0, 40.0, 30.0, 12.0)
    grid.drones.append(d1)
    start, end = b.mk("mml", "InitialTask", name="start"), b.mk("mml", "FinalTask", name="end")
    b.mission.graph.tasks.extend([start, grid, end])
    b.seq(start, grid)
    b.seq(grid, end)
    transform(ws, b.save(folder / "grid.xmi"), folder / "plan", scripts=False)
    return folder / "plan"
