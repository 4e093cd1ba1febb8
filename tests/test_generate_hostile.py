"""Hostile model strings reach the generated scripts only as data (tests/data/hostile/names.json)."""

from __future__ import annotations

import ast
import io
import json
import re
import subprocess
import sys
import tokenize
from pathlib import Path

import pytest

from flyaq.generate import generate
from flyaq.models import ModelSet
from helpers.qbl import build_mission, flakes

CORPUS = json.loads((Path(__file__).parent / "data" / "hostile" / "names.json").read_text())["strings"]


def hostile_names(h):
    return {"d1": h, "d2": h + "\n2" if h else "", "task": h, "target": h, "m": h, "m2": h + "'", "done1": h,
            "done2": "\"" + h, "action": h, "state": h, "mission": h, "report": h}


def identifiers(tree):
    out = set()
    for node in ast.walk(tree):
        for attr in ("id", "attr", "name", "arg", "asname", "module"):
            v = getattr(node, attr, None)
            if isinstance(v, str):
                out.add(v)
        if isinstance(node, ast.alias):
            out.add(node.name)
    return out


def code_tokens(text):
    """Every token that is neither a string literal nor a comment."""
    skip = {tokenize.STRING, tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE}
    return [(t.type, t.string) for t in tokenize.generate_tokens(io.StringIO(text).readline) if t.type not in skip]


def comments(text):
    return [t.string for t in tokenize.generate_tokens(io.StringIO(text).readline) if t.type == tokenize.COMMENT]


def constants(tree):
    return {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}


@pytest.fixture(scope="module", params=["pymavlink", "dronekit"])
def flavor_runs(request, tmp_path_factory):
    flavor = request.param
    # one ModelSet for the 57 missions (each a root of its own): a new one per mission was 0.25 s of metamodel
    # loading of the 0.3 s each mission cost, and the scripts are byte for byte the same either way
    ms = ModelSet()
    base = tmp_path_factory.mktemp(f"base-{flavor}")
    generate(build_mission(ms=ms), base, flavor=flavor)
    baseline = {p.name: (base / "scripts" / p.name).read_text() for p in (base / "scripts").glob("d*.py")}
    runs = []
    for i, h in enumerate(CORPUS):
        out = tmp_path_factory.mktemp(f"h{i}-{flavor}")
        paths = generate(build_mission(hostile_names(h), ms=ms), out, flavor=flavor)
        runs.append((h, out, [p for p in paths if p.suffix == ".py" and p.name != "flyaq_runtime.py"]))
    return flavor, baseline, runs


def test_hostile_scripts_compile_flake_and_keep_strings_as_data(flavor_runs):
    flavor, baseline, runs = flavor_runs
    base_d1 = baseline["d1.py"]
    base_ids = identifiers(ast.parse(base_d1))
    base_tokens = code_tokens(base_d1)
    for h, out, scripts in runs:
        assert len(scripts) == 2
        d1 = scripts[0]
        text = d1.read_text()
        assert text.isascii(), ascii(h)[:60]
        tree = ast.parse(text)
        n, report = flakes(d1)
        assert n == 0, (ascii(h)[:60], report)
        # the code is the same as for benign names: only literals and comments differ
        assert identifiers(tree) <= base_ids, ascii(h)[:60]
        assert code_tokens(text) == base_tokens, ascii(h)[:60]
        for c in comments(text):
            assert re.fullmatch(r"#[ -~]*", c) and "__import__" not in c and "{{" not in c and "'" not in c, c
        consts = constants(tree)
        # the exact strings are there, as literals
        assert h in consts and h + "'" in consts and "\"" + h in consts
        if h:
            assert tree.body[0] is not None and any(
                isinstance(s, ast.Assign) and s.targets[0].id == "DRONE_NAME" and s.value.value == h
                for s in tree.body if isinstance(s, ast.Assign) and isinstance(s.targets[0], ast.Name))


def test_file_names_are_safe_and_unique(flavor_runs):
    _, _, runs = flavor_runs
    for h, out, scripts in runs:
        stems = [p.stem for p in scripts]
        assert len(set(stems)) == 2
        for s in stems:
            assert re.fullmatch(r"[a-z_][a-z0-9_]{0,45}", s), (ascii(h)[:40], s)
            assert s not in ("flyaq_runtime", "ground", "swarm")
        swarm = json.loads((out / "swarm.json").read_text())
        assert [d["name"] for d in swarm["drones"]] == [h, h + "\n2" if h else ""]
        assert [d["id"] for d in swarm["drones"]] == stems


def test_names_colliding_after_sanitising_are_deduplicated(tmp_path):
    paths = generate(build_mission({"d1": "a b", "d2": "A-B"}), tmp_path)
    assert [p.name for p in paths][:2] == ["a_b.py", "a_b_2.py"]


def test_import_and_help_create_no_file(flavor_runs, tmp_path):
    flavor, _, runs = flavor_runs
    scripts = [str(p) for _, _, ps in runs for p in ps]
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    loader = ("import runpy, sys\n"
              "for p in sys.argv[1:]:\n"
              "    g = runpy.run_path(p, run_name='generated')\n"
              "    assert callable(g['main']) and g['INITIAL'] in g['STATES']\n")
    r = subprocess.run([sys.executable, "-c", loader, *scripts], cwd=cwd, capture_output=True, text=True,
                       timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    payload = [p for h, _, ps in runs if "PWNED" in h for p in ps]
    for p in payload[:6]:
        r = subprocess.run([sys.executable, str(p), "--help"], cwd=cwd, capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr[-2000:]
        assert "--connect" in r.stdout
    for _, out, _ in runs:
        assert not list(out.rglob("PWNED"))
    assert not list(cwd.rglob("PWNED")) and not Path("PWNED").exists()
