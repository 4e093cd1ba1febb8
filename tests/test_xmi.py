"""XMI round trips of every example (with its extension metamodels) and atomic saving."""

import math
from pathlib import Path

import pytest
from pyecore.resources import xmi as pyecore_xmi

from flyaq.paths import element_path
from flyaq.models import atomic_write
from flyaq.workspace import Workspace

ROOT = Path(__file__).resolve().parent.parent
SOLAR = ROOT / "examples" / "extensions" / "solar"
EXAMPLES = [
    (ROOT / "examples/public_event/mission.xmi", ()),
    (ROOT / "examples/search_then_sweep/mission.xmi", ()),
    (ROOT / "examples/volume_inspection/mission.xmi", ()),
    (SOLAR / "mission.xmi", (SOLAR,)),
]


def snapshot(root):
    """Plain data for every element: class, attribute values, references by element path, in containment order."""
    out = []
    for obj in [root, *root.eAllContents()]:
        entry = {"path": element_path(obj), "class": f"{obj.eClass.ePackage.nsURI}#{obj.eClass.name}"}
        for feat in obj.eClass.eAllStructuralFeatures():
            value = obj.eGet(feat)
            if getattr(feat, "is_attribute", False):
                values = list(value) if feat.many else [value]
                entry[feat.name] = [str(v) if not isinstance(v, float) or math.isfinite(v) else repr(v)
                                    for v in values]
            elif not feat.containment:
                values = list(value) if feat.many else ([value] if value is not None else [])
                entry[feat.name] = [element_path(v) for v in values]
        out.append(entry)
    # pyecore walks containments in the order features were set, which loading and building need not share
    return sorted(out, key=lambda e: e["path"])


@pytest.mark.parametrize("path,exts", EXAMPLES, ids=[p.parent.name for p, _ in EXAMPLES])
def test_round_trip_keeps_every_element_and_value(path, exts, tmp_path):
    ws = Workspace(extension_dirs=exts)
    original = snapshot(ws.load_mission(path))
    out = tmp_path / "copy.xmi"
    ws.models.save(ws.load_mission(path), out)
    again = snapshot(Workspace(extension_dirs=exts).load_mission(out))
    assert again == original
    assert len(original) > 20
    assert len({e["path"] for e in original}) == len(original)  # every element is identified by its path
    # a second save of the reloaded copy is byte-identical (saving is deterministic)
    ws2 = Workspace(extension_dirs=exts)
    out2 = tmp_path / "copy2.xmi"
    ws2.models.save(ws2.load_mission(out), out2)
    assert out2.read_bytes() == out.read_bytes()


def test_failing_save_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    ws = Workspace()
    mission = ws.load_mission(EXAMPLES[0][0])
    target = tmp_path / "mission.xmi"
    target.write_text("old contents")

    def broken_save(self, output=None, options=None):
        Path(output.plain).write_text("<half a file")
        raise OSError("disk full")

    monkeypatch.setattr(pyecore_xmi.XMIResource, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        ws.models.save(mission, target)
    assert target.read_text() == "old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.xmi"]


def test_successful_save_replaces_the_file_and_leaves_no_temporary(tmp_path):
    ws = Workspace()
    target = tmp_path / "mission.xmi"
    target.write_text("old contents")
    ws.models.save(ws.load_mission(EXAMPLES[0][0]), target)
    assert "public_event" in target.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.xmi"]


def test_atomic_write_failure_keeps_the_old_file(tmp_path):
    target = tmp_path / "plan.txt"
    target.write_bytes(b"old")
    with pytest.raises(TypeError):
        atomic_write(target, "not bytes")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.txt"]


def test_written_files_get_the_mode_of_any_new_file_not_a_private_temporary(tmp_path):
    # the temporary file a save renames into place is made private by mkstemp; the plan a team shares is not
    import os
    import stat

    ws = Workspace()
    mission = ws.load_mission(EXAMPLES[0][0])
    target = tmp_path / "copy.xmi"
    ws.models.save(mission, target)
    atomic_write(tmp_path / "notes.txt", b"x")
    mask = os.umask(0o022)
    os.umask(mask)
    for path in (target, tmp_path / "notes.txt"):
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask, path
