"""Every bundled example's output models (built in process), and the same model saved by pyecore and the fast writer."""

from pathlib import Path

from flyaq.models import writer
from flyaq.transform import build_models
from flyaq.workspace import Workspace
from helpers import EXAMPLES, SOLAR

__all__ = ["BUNDLED_MISSIONS", "save_both", "output_models"]

# (mission file, extension folders) of every bundled example
BUNDLED_MISSIONS = [(p, ()) for p in sorted(EXAMPLES.glob("*/mission.xmi"))] + [(SOLAR / "mission.xmi", (SOLAR,))]


def save_both(ms, root, folder: Path, name: str, monkeypatch, extra_roots=()):
    """Save with pyecore and with the fast writer; return both files' bytes and whether the fast path was taken."""
    monkeypatch.setattr(writer, "FAST_XMI", False)
    ms.save(root, folder / f"{name}.pyecore.xmi", extra_roots=extra_roots)
    monkeypatch.setattr(writer, "FAST_XMI", True)
    res = ms.new_resource(folder / f"{name}.probe.xmi")
    res.append(root)
    for extra in extra_roots:
        res.append(extra)
    taken = writer.fast_xmi_bytes(res) is not None
    ms.save(root, folder / f"{name}.xmi", extra_roots=extra_roots)
    return (folder / f"{name}.pyecore.xmi").read_bytes(), (folder / f"{name}.xmi").read_bytes(), taken


def output_models(path, exts):
    ws = Workspace(extension_dirs=exts)
    mission = ws.load_mission(path)
    models = build_models(ws, mission)
    trace = models.context.trace.to_model(ws.models, "mml2qbl", mission, models.qbl)
    return ws, {"mission": mission, "mission.qbl": models.qbl, "divide": models.divide, "appr": models.appr,
                "cover": models.cover, "trace": trace}
