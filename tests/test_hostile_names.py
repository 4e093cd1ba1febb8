"""Hostile names in every name slot of a mission (mission, drones, drone model, tasks, no-fly zones, obstacle) stay
data in every output: map (in headless Chromium: no script runs, names shown as text, CSP on), static map,
timeline, the four export formats, scripts and the terminal; nothing is written outside the plan folder."""

import json
import os
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from flyaq.cli import cli
from flyaq.escaping import MAX_NAME_LENGTH, file_slugs
from flyaq.export import load_plan_data, path_runs
from flyaq.planfolder import plan_digest
from flyaq.validate import validate_mission
from flyaq.workspace import Workspace

from helpers import EXAMPLES
from helpers.cli import run_cli

CHROMIUM = "/usr/bin/chromium"
PWN_HTML = ["</script><script>window.__pwned=1;console.log('pwned')</script>",
            "<img src=x onerror=\"window.__pwned=1;console.log('pwned')\">",
            "${window.__pwned=1}${console.log('pwned')}"]


def _variants(tmp):
    """Two missions: template, HTML and JavaScript payloads; then paths, markup, controls, quotes, mathtext."""
    makedirs = "{{ lipsum.__globals__.os.makedirs('%s') }}" % (tmp / "pwned")
    return {
        "code": {"mission": "{{ 6*7 }}", "drones": [makedirs, PWN_HTML[0], PWN_HTML[1]], "model": PWN_HTML[2],
                 "tasks": ["{{ 6*7 }}", PWN_HTML[1]], "nofly": [PWN_HTML[0], makedirs], "obstacle": PWN_HTML[2]},
        "paths": {"mission": "/tmp/abs", "drones": ["../../x", "/tmp/abs", "[red]x[/red] \u009b31m \u202eq"],
                  "model": "../../x", "tasks": ["$\\nosuchcommand{x}$ $x^2$", "it's \"q\" \\ back\\"],
                  "nofly": ["../../x", "[bold]b[/bold]"], "obstacle": "a\\$b$ $"},
    }


def _hostile_mission(names, path):
    ws = Workspace()
    m = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    m.name = names["mission"]
    for d, n in zip(m.swarm.drones, names["drones"]):
        d.name = n
    m.swarm.models[0].name = names["model"]
    for t, n in zip([t for t in m.graph.tasks if t.name in ("PGT", "RT")], names["tasks"]):
        t.name = n
    for z, n in zip(m.context.noFlyZones, names["nofly"]):
        z.name = n
    m.context.obstacles[0].name = names["obstacle"]
    ws.models.save(m, path)
    return path


def _listing(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.fixture(scope="module", params=["code", "paths"])
def hostile(request, tmp_path_factory):
    """(names, plan folder, listing of the tree outside the plan folder before and after, CLI outputs)."""
    base = tmp_path_factory.mktemp(f"hostile-{request.param}")
    work = base / "a" / "b"
    work.mkdir(parents=True)
    names = _variants(base)[request.param]
    mission = _hostile_mission(names, work / "mission.xmi")
    before = _listing(base)
    plan = work / "plan"
    runner, outputs = CliRunner(), {}
    old = os.getcwd()
    os.chdir(work)  # a relative '../../x' would land in base
    try:
        for args in (["transform", mission, "-o", plan],
                     ["map", plan, "--png", plan / "map.png"], ["timeline", plan],
                     *[["export", plan, "--format", f] for f in ("plan", "waypoints", "geojson", "kml")]):
            res = runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)
            assert res.exit_code == 0, (args, res.output)
            outputs[args[0] if args[0] != "export" else args[-1]] = res.output
    finally:
        os.chdir(old)
    made = {p for p in _listing(base) if not p.startswith(str(plan.relative_to(base)))}
    return names, plan, before, sorted(made), outputs


def test_nothing_is_created_outside_the_plan_folder(hostile):
    names, plan, before, after, _ = hostile
    assert after == before
    assert "pwned" not in after  # the makedirs payload's folder
    assert not Path("/tmp/abs").exists() and not Path("/tmp/abs.plan").exists()


def test_exports_and_scripts_share_one_safe_slug_per_drone(hostile):
    names, plan, *_ = hostile
    slugs, _ = file_slugs(names["drones"])
    assert sorted(p.stem for p in (plan / "scripts").glob("*.py") if p.stem != "flyaq_runtime") == sorted(slugs)
    for ext in (".plan", ".waypoints"):
        assert sorted(p.stem for p in plan.glob(f"*{ext}")) == sorted(slugs)
    assert all(re.fullmatch(r"[a-z_][a-z0-9_]*", s) for s in slugs)
    digest = plan_digest(plan)
    assert all(json.loads((plan / f"{s}.plan").read_text())["flyaqPlan"] == digest for s in slugs)
    listed = json.loads((plan / "flyaq-exports.json").read_text())
    assert listed["flyaqPlan"] == digest and sorted(listed["files"]) == sorted(f"{s}.waypoints" for s in slugs)


def test_names_are_data_in_geojson_kml_and_pngs(hostile):
    from lxml import etree

    names, plan, *_ = hostile
    fc = json.loads((plan / "plan.geojson").read_text())
    assert fc["name"] == names["mission"] and fc["flyaqPlan"] == plan_digest(plan)
    assert {f["properties"].get("drone") for f in fc["features"]} - {None} == set(names["drones"])
    kml = etree.parse(str(plan / "plan.kml"))
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    assert kml.findtext("k:Document/k:name", namespaces=ns) == names["mission"]
    assert set(names["drones"]) <= {e.text for e in kml.iterfind(".//k:Folder/k:name", ns)}
    for png in ("map.png", "timeline.png"):
        from PIL import Image

        assert Image.open(plan / png).text["flyaq-plan"] == plan_digest(plan)


def test_terminal_output_shows_names_as_text(hostile):
    names, _, _, _, outputs = hostile
    out = outputs["transform"]
    assert "\u009b" not in out and "\u202e" not in out and "42" not in out.split("\n")[0]
    if names["drones"][2].startswith("[red]"):
        assert "[red]x[/red]" in out and "\\x9b31m" in out and "\\u202eq" in out


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="no /usr/bin/chromium")
def test_map_runs_no_model_script_and_shows_names_as_text(hostile):
    from playwright.sync_api import sync_playwright

    names, plan, *_ = hostile
    html = (plan / "map.html").read_text()
    csp = re.search(r'<meta http-equiv="Content-Security-Policy" content="([^"]+)"', html).group(1)
    assert "default-src 'none'" in csp and "unsafe-inline" not in csp and "unsafe-eval" not in csp
    assert re.search(r"script-src 'sha256-[A-Za-z0-9+/=]+' 'sha256-[A-Za-z0-9+/=]+';", csp)
    assert "img-src data:;" in csp
    runs = sum(len(path_runs(d)) for d in load_plan_data(Workspace(), plan).drones)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page()
        console, errors = [], []
        page.on("console", lambda m: console.append(m.text))
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(plan.joinpath("map.html").as_uri())
        page.wait_for_function("window.flyaqMap !== undefined", timeout=10000)
        tips = page.evaluate("""() => { var out = [];
            window.flyaqMap.eachLayer(function (l) { if (l.getTooltip && l.getTooltip()) {
                l.openTooltip(l.getLatLng ? l.getLatLng() : l.getBounds().getCenter());
                out.push(l.getTooltip().getElement().textContent); } });
            return out; }""")
        page.wait_for_timeout(200)
        legend = page.inner_text("#flyaq-legend")
        legend_lines = page.evaluate(
            "Array.from(document.querySelectorAll('#flyaq-legend > *')).map(e => e.textContent)")
        labels = page.evaluate(
            "Array.from(document.querySelectorAll('.leaflet-control-layers label')).map(e => e.textContent.trim())")
        pwned = page.evaluate("typeof window.__pwned")
        paths = page.evaluate("document.querySelectorAll('svg path.flyaq-path').length")
        images = page.evaluate("document.querySelectorAll('img[src=\"x\"]').length")
        browser.close()
    assert pwned == "undefined" and not any("pwned" in c for c in console), console
    assert not errors and images == 0, errors
    assert not [c for c in console if "Content Security Policy" in c], console
    assert paths == runs
    assert legend_lines[0] == names["mission"] and "42" not in legend
    assert set(names["drones"]) <= set(legend_lines)
    assert all(f"drone {n}" in labels for n in names["drones"]), labels
    text = "\n".join(tips)
    for n in [*names["drones"], *names["tasks"], *names["nofly"], names["obstacle"]]:
        assert n in text, n


def test_a_name_past_the_limit_is_refused_naming_class_and_prefix(tmp_path):
    ws = Workspace()
    m = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    m.swarm.drones[0].name = "x" * 10_000
    m.context.noFlyZones[0].name = "n" * MAX_NAME_LENGTH  # at the limit: accepted
    problems = validate_mission(ws, m)
    assert len(problems) == 1 and len(problems[0]) < 200, problems
    assert problems[0].startswith("Drone 'xxxx") and "10,000 characters" in problems[0]
    ws.models.save(m, tmp_path / "long.xmi")
    res = run_cli("transform", tmp_path / "long.xmi", "-o", tmp_path / "out", timeout=120)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert "limit of 200" in res.stderr and max(map(len, res.stderr.splitlines())) < 200
    assert not (tmp_path / "out").exists()


def test_an_ansi_escape_in_a_name_is_refused_as_not_well_formed_xml(tmp_path):
    # XML 1.0 cannot hold ESC (raw or as &#27;): such a mission file is one error line, never a name on a terminal
    raw = (EXAMPLES / "public_event" / "mission.xmi").read_bytes()
    for k, name in enumerate((b"\x1b[31mx", b"&#27;[31mx")):
        path = tmp_path / f"esc{k}.xmi"
        path.write_bytes(raw.replace(b'name="d1"', b'name="' + name + b'"', 1))
        res = run_cli("validate", path, timeout=60)
        assert res.returncode == 2 and "not a well-formed model file" in res.stderr, res.stderr
        assert "Traceback" not in res.stderr and "\x1b" not in res.stderr
