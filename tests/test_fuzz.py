"""The mutation fuzzer: its CI run on a fixed seed finds no bug (no traceback, timeout or crash, every exit-0 plan
passes flyaq check, every hostile string inert), and its detectors see what they are meant to see, so that a clean
run means something. The CI run's table goes into the test log (conftest's terminal summary)."""

import json
import random

import pytest
from lxml import etree

from flyaq.fuzz import classify, format_table, make_variant, report_text, run_fuzz
from flyaq.fuzz.hostile import HOSTILE_STRINGS
from flyaq.fuzz.inert import (CHROMIUM, browser_findings, listing, output_findings, script_findings,
                              terminal_findings)
from flyaq.fuzz.mutate import CLASSES, mutate
from flyaq.fuzz.run import Variant, run_variants

from helpers import EXAMPLES

PE = (EXAMPLES / "public_event" / "mission.xmi").read_bytes()
LEAFLET = EXAMPLES.parent / "src" / "flyaq" / "export" / "vendor" / "leaflet-1.9.4" / "leaflet.js"

# The CI run: a fixed seed, 20 variants (every class twice; the size class started first), each run to its end
# whatever the machine's load (a start deadline made the count depend on the load: 15 of 30 ran at load 7). A
# variant is every command of the pipeline (validate, transform, check, map --png, timeline, 4 exports, generate,
# Chromium for planted strings); the largest of seed 1, a 20,000-vertex task zone (the README's Divide benchmark
# size), and #6, 2,000 no-fly zones, took 20-22 s alone on the 2-core machine at load 3.5-6 (15.6 s CPU) and over
# 60 s beside the other variants on a machine loaded by other jobs. The time limit only guards against a run that
# never ends: 300 s, as the suite runs on both cores (pytest-xdist) and the other worker's tests share them: both
# variants overran 120 s there at load 13 (68 and 74 s with nothing else of the suite beside them at load 8).
CI_SEED, CI_VARIANTS, CI_TIME_LIMIT, CI_VARIANT_TIMEOUT = 1, 20, 900.0, 300.0


# slow: it runs Chromium on the variants' maps and keeps both cores busy for 25-60 s; a suite on several cores
# starts it among the first (tests/conftest.py) instead of leaving it to run alone at the end
@pytest.mark.slow
def test_ci_run_on_a_fixed_seed_finds_no_bug(record_property):
    report = run_fuzz(seed=CI_SEED, variants=CI_VARIANTS, time_limit=CI_TIME_LIMIT,
                      variant_timeout=CI_VARIANT_TIMEOUT)
    text = report_text(report)
    record_property("fuzz_table", text)  # tests/conftest.py prints it at the end of the test log
    # the run exercised every mutation class and got exit-0 plans through check, map and exports
    assert {r.variant.kind for r in report.results} == set(CLASSES), text
    assert len(report.results) == CI_VARIANTS, text
    assert any(r.outcome == "valid plan, check safe" for r in report.results), text
    assert not [r.outcome for r in report.bugs], text


def test_variants_are_reproducible_and_cover_every_class():
    a, b = make_variant(7, 3), make_variant(7, 3)
    assert (a.data, a.description, a.base) == (b.data, b.description, b.base)
    assert {make_variant(7, i).kind for i in range(len(CLASSES))} == set(CLASSES)
    assert make_variant(7, 4).data != make_variant(8, 4).data or make_variant(7, 4).kind != make_variant(8, 4).kind


@pytest.mark.parametrize("kind", [k for k in CLASSES if k not in ("huge-list", "deep-nesting")])
def test_every_operator_changes_the_mission(kind):
    seen = set()
    for i in range(8):
        data, change = mutate(PE, kind, random.Random(i))
        assert change.kind == kind and change.description
        assert data != PE
        seen.add(data)
    assert len(seen) > 2  # the generator drives the choices


def test_size_operators_stay_inside_the_input_cap():
    # generator seeds whose choices are small (the large ones take seconds to make: the fuzzer's runs cover them)
    for kind, i in (("huge-list", 2), ("huge-list", 4), ("deep-nesting", 1), ("deep-nesting", 2)):
        data, change = mutate(PE, kind, random.Random(i))
        assert len(PE) < len(data) <= 60 * 1024 * 1024, change.description
        etree.fromstring(data, etree.XMLParser(huge_tree=True))  # still well-formed XML


def test_deep_nesting_writes_every_level():
    # 100,000 levels are spliced as text (lxml took minutes, in the runner's parent); libxml2 parses at most a few
    # thousand levels, so the count is of the tags themselves, each opened and closed once, in nesting order
    data, change = mutate(PE, "deep-nesting", random.Random(11))
    assert change.description == "100000 nested <vertices> inside vertices in base", change.description
    run = b"<vertices>" * 100_000 + b"</vertices>" * 100_000
    start = data.index(run)
    assert data.count(b"<vertices>") == 100_000 and data.count(b"</vertices>") == 100_001  # and the host's own
    assert data[:start].rsplit(b"<", 1)[1].startswith(b"vertices ")  # inside the element the operator chose
    assert len(PE) < len(data) <= 60 * 1024 * 1024


def test_hostile_placeholders_reach_the_file():
    for i in range(40):
        data, change = mutate(PE, "hostile-string", random.Random(i))
        if change.planted and "@CANARY@" in change.planted[0]:
            assert b"@CANARY@" in data
            break
    else:
        pytest.fail("no variant planted a string aimed at the canary")
    assert len(HOSTILE_STRINGS) == len(set(HOSTILE_STRINGS))


def test_doctype_and_raw_bytes_are_not_xml_flyaq_may_accept():
    kinds = set()
    for i in range(30):
        data, change = mutate(PE, "doctype", random.Random(i))
        assert b"<!DOCTYPE" in data.upper()
        kinds.add(change.description.split(",")[0])
    assert len(kinds) >= 4


# -- the detectors see what they must --------------------------------------------------------------------------

def test_classify_orders_the_outcomes():
    ok = {"cmd": "transform", "code": 0, "stdout": "", "stderr": "", "tb": None}
    safe = {"cmd": "check", "code": 0, "stdout": "plan is safe", "stderr": "", "tb": None}
    assert classify({"steps": [ok, safe]})[0] == "valid plan, check safe"
    assert classify({"steps": [ok, dict(safe, code=1, stdout="violation: d1 in NF1")]})[0] == \
        "check found violations"
    assert classify({"steps": [ok, dict(safe, tb="Traceback ...\nKeyError: 'x'")]}) == \
        ("traceback", "check: KeyError: 'x'")
    assert classify({"steps": [dict(ok, code=2, stderr="error: a\nb\n")]})[0] == "garbled error"
    assert classify({"steps": [dict(ok, code=2, stderr="")]})[0] == "garbled error"
    assert classify({"steps": [dict(ok, code=2, stderr="error: a\nerror: b\n2 problem(s); nothing written.\n")]})[0] \
        == "refused exit 2 (one error line)"
    assert classify({"steps": [dict(ok, code=1)]})[0] == "bad exit status"
    assert classify({"steps": [ok], "hostile": ["x"], "outside": ["y"]})[0] == "hostile string active"
    assert classify({"timeout": "no result"})[0] == "timeout"
    table = format_table([("delete", "timeout"), ("delete", "valid plan, check safe"), ("retype", "timeout")])
    assert "| delete " in table and "| total " in table and table.count("\n") == 4


def test_script_findings_see_a_broken_literal_and_a_breakout(tmp_path):
    (tmp_path / "scripts").mkdir()
    (tmp_path / "scripts" / "ok.py").write_text("NAME = \"x'); __import__('os').makedirs('/c/py-pwned'); ('\"\n")
    assert script_findings(tmp_path) == []
    (tmp_path / "scripts" / "out.py").write_text("say('x'); __import__('os').makedirs('/c/py-pwned'); ('')\n")
    (tmp_path / "scripts" / "bad.py").write_text("NAME = 'it's'\n")
    found = script_findings(tmp_path)
    assert any("bad.py: does not compile" in f for f in found)
    assert any("out.py: a model string became code" in f for f in found)


def test_output_and_terminal_findings(tmp_path):
    (tmp_path / "a.geojson").write_text('{"name": "x"')
    (tmp_path / "b.kml").write_text("<kml><name>FZEVAL</name></kml>")
    (tmp_path / "c.plan").write_text(json.dumps({"name": "{{ 'FZ' ~ 'EVAL' }}"}))
    evaluated, broken = output_findings(tmp_path)
    assert [f.split(":")[0] for f in evaluated] == ["b.kml"] and [f.split(":")[0] for f in broken] == ["a.geojson"]
    assert terminal_findings("drone \x1b]0;PWNED\x07", ()) and terminal_findings("\x9b31m", ())
    assert terminal_findings("plan of FZMARK", ("[red]FZMARK[/red]",))
    assert not terminal_findings("plan of [red]FZMARK[/red]", ("[red]FZMARK[/red]",))
    assert listing(tmp_path) == {"a.geojson", "b.kml", "c.plan"}


def _leaflet_page(tip_js: str) -> str:
    return (f"<!DOCTYPE html><html><head><script>{LEAFLET.read_text()}</script></head><body>"
            "<div id='m' style='height:300px'></div><script>var map = L.map('m').setView([42.35, 13.4], 15);"
            f"L.polygon([[42.35,13.39],[42.36,13.39],[42.36,13.40]]).bindTooltip({tip_js}).addTo(map);"
            "</script></body></html>")


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install chromium)")
def test_browser_findings_open_tooltips_and_see_a_script_run(tmp_path):
    # a tooltip's HTML exists only once it is shown: the check must open it to see its markup act
    hostile = tmp_path / "hostile.html"
    hostile.write_text(_leaflet_page(json.dumps("<img src=x onerror=\"document.title='PWNED'\">")))
    found, note = browser_findings(hostile, tmp_path / "b1")
    assert found and "PWNED" in found[0] and note == "chromium: 1 tooltips/popups opened"
    inert = tmp_path / "inert.html"
    inert.write_text(_leaflet_page(json.dumps("&lt;img src=x onerror=\"document.title='PWNED'\"&gt;")))
    assert browser_findings(inert, tmp_path / "b2")[0] == []


def test_a_planted_bug_is_found(tmp_path, monkeypatch):
    # the runner reports what a command does wrong: a map writer that evaluates names as templates
    import jinja2

    from flyaq.export import mapview

    real = mapview.write_map

    def evaluating(plan, out, **kw):
        path = real(plan, out, **kw)
        text = path.read_text()
        for d in plan.drones:
            text += jinja2.Template(d.name).render()
        path.write_text(text)
        return path

    monkeypatch.setattr(mapview, "write_map", evaluating)
    tree = etree.fromstring(PE)
    for drone in tree.iter("drones"):
        drone.set("name", "{{ 'FZ' ~ 'EVAL' }}-" + drone.get("name"))
    planted = Variant(0, 0, "public_event", "hostile-string", "every drone name a template",
                      etree.tostring(tree, xml_declaration=True, encoding="UTF-8"), ("{{ 'FZ' ~ 'EVAL' }}",))
    report = run_variants(0, [planted], 1, variant_timeout=60, keep=tmp_path / "keep")
    [result] = report.results
    assert result.outcome == "hostile string active", report_text(report)
    assert "map.html: holds FZEVAL" in result.detail
    assert (tmp_path / "keep" / "seed0-0000-hostile-string.xmi").read_bytes() == planted.data
