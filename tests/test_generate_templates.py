"""The template folders: both flavours share every template they print alike, and a flavour overrides a shared one
only by holding a file of the same name."""

from __future__ import annotations

import shutil
from importlib import resources

import pytest

from flyaq.errors import FlyaqError
from flyaq.generate import build, render_script
from flyaq.generate.render import FLAVORS, SHARED_TEMPLATES, make_environment, template_folders
from helpers.qbl import build_mission

INSTALLED = resources.files("flyaq.generators")


def _scripts(env, root):
    return {s.file_name: render_script(env, s) for s in build(root).scripts}


def test_no_template_is_copied_between_flavours():
    own = {f: {p.name: p.read_bytes() for p in template_folders(f)[0].glob("*.j2")} for f in FLAVORS}
    shared = {p.name for p in template_folders(FLAVORS[0])[1].glob("*.j2")}
    assert {"state.j2", "groundwait.j2", "hover.j2"} <= shared
    same = [n for n in own["pymavlink"] if own["dronekit"].get(n) == own["pymavlink"][n]]
    assert same == [], f"byte-identical in both flavours, belongs in {SHARED_TEMPLATES}/: {same}"


@pytest.mark.parametrize("flavor", FLAVORS)
def test_every_template_the_view_model_names_is_found(flavor):
    env = make_environment(flavor)
    view = build(build_mission())
    names = {"script.py.j2"} | {s.template for sc in view.scripts for s in sc.states}
    names |= {t.op.template for sc in view.scripts for s in sc.states for t in s.transitions}
    names |= {t.action.template for sc in view.scripts for s in sc.states for t in s.transitions if t.action}
    for name in names:
        path = env.get_template(name).filename
        assert str(path).startswith(tuple(str(f) for f in template_folders(flavor))), (name, path)
    assert _scripts(env, build_mission())  # renders


def test_a_flavour_overrides_a_shared_template_by_its_own_file(tmp_path):
    root = tmp_path / "generators"
    shutil.copytree(str(INSTALLED), root, ignore=shutil.ignore_patterns("__pycache__"))
    model = build_mission()
    before = {f: _scripts(make_environment(f), model) for f in FLAVORS}
    # the copied folders render exactly what the installed ones do
    assert {f: _scripts(make_environment(f, root), model) for f in FLAVORS} == before
    final = (root / SHARED_TEMPLATES / "final.j2").read_text()
    (root / "dronekit" / "final.j2").write_text(final.replace("the mission is over", "DRONEKIT OVERRIDE"))
    after = {f: _scripts(make_environment(f, root), model) for f in FLAVORS}
    assert after["pymavlink"] == before["pymavlink"]
    for name, text in after["dronekit"].items():
        assert "DRONEKIT OVERRIDE" in text and "the mission is over" not in text
        assert text == before["dronekit"][name].replace("the mission is over", "DRONEKIT OVERRIDE")


def test_an_unknown_flavour_is_refused_in_one_line():
    with pytest.raises(FlyaqError, match="unknown flavour 'ardupilot'"):
        template_folders("ardupilot")
