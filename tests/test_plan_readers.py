"""The readers of a plan folder (the checker, the exports) refuse a folder that holds no plan alike, in one line
naming it (flyaq.planfolder.load_plan_models)."""

from __future__ import annotations

import shutil

import pytest

from flyaq.check.plan import load_plan
from flyaq.errors import FlyaqError
from flyaq.export.plan import load_plan_data
from flyaq.workspace import Workspace
from helpers import EXAMPLES

READERS = (load_plan, load_plan_data)


def _refusals(ws, folder):
    out = []
    for read in READERS:
        with pytest.raises(FlyaqError) as err:
            read(ws, folder)
        out.append(str(err.value))
    assert out[0] == out[1] and "\n" not in out[0]
    return out[0]


def test_a_folder_without_a_plan_is_refused_alike(tmp_path):
    ws = Workspace()
    assert _refusals(ws, tmp_path / "missing") == f"{tmp_path / 'missing'}: no such plan folder"
    (tmp_path / "afile").write_text("x")
    assert _refusals(ws, tmp_path / "afile") == f"{tmp_path / 'afile'}: not a folder"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _refusals(ws, empty) == f"{empty}: no mission.xmi (run flyaq transform first)"
    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", empty / "mission.xmi")
    assert _refusals(ws, empty) == f"{empty}: no mission.qbl.xmi (run flyaq transform first)"
    # a mission where the behaviours belong
    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", empty / "mission.qbl.xmi")
    assert _refusals(ws, empty) == (f"{empty / 'mission.qbl.xmi'}: the root element is Mission, not a "
                                    "BehaviourModel")
