"""flyaq map: the offline Leaflet map rendered in headless Chromium (no JavaScript error, one path layer per
drone), the flown tracks beside the planned ones, and the static PNG."""

import base64
import csv
import hashlib
import re
import shutil
import subprocess

import click
import pytest
from click.testing import CliRunner
from lxml import html as lhtml

from flyaq.export import load_plan_data, path_runs
from flyaq.export.cli import register
from flyaq.export.mapview import drone_classes, map_html, read_tracks
from flyaq.planfolder import csv_stamp, plan_digest
from flyaq.export.staticmap import write_png
from flyaq.workspace import Workspace


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
COLLECTOR = ("<script>window.__errs=[];window.onerror=function(m,s,l){window.__errs.push(String(m)+' line '+l);};"
             "window.addEventListener('load',function(){setTimeout(function(){var p=document.createElement('pre');"
             "p.id='flyaq-errors';p.textContent=JSON.stringify(window.__errs);document.body.appendChild(p);},300);});"
             "</script>")


def _with_collector(text):
    """The page with the error collector first in its head and allowed by the page's Content-Security-Policy."""
    body = COLLECTOR[len("<script>"):-len("</script>")]
    digest = base64.b64encode(hashlib.sha256(body.encode()).digest()).decode()
    assert "script-src " in text
    return text.replace("script-src ", f"script-src 'sha256-{digest}' ", 1).replace("<head>", "<head>" + COLLECTOR, 1)


@pytest.fixture(scope="module")
def pe(tmp_path_factory, example_plans):
    folder = tmp_path_factory.mktemp("pe") / "plan"
    shutil.copytree(example_plans("public_event"), folder)  # the session's one transform of the public event
    return Workspace(), folder


def _telemetry(plan, folder):
    """A synthetic flight: every drone along its planned segments, 0.5 m east of the plan."""
    digest = plan_digest(folder) if folder == plan.folder else None
    with open(folder / "telemetry.csv", "w", newline="") as fh:
        if digest is not None:
            fh.write(csv_stamp(digest))  # telemetry of this very plan
        w = csv.writer(fh)
        w.writerow(["time", "drone", "latitude", "longitude", "altitude", "heading", "groundspeed", "mode",
                    "armed", "battery"])
        for d in plan.drones:
            for s in d.segments:
                w.writerow([f"{s.end:.2f}", d.name, s.to[1], s.to[0] + 0.5 / 82000, s.to[2], 0, 5, "GUIDED", 1, 90])


def _render(path, tmp_path, budget_ms=4000):
    """The DOM after the page ran (Chromium's --dump-dom), with the injected error collector's report."""
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
           f"--user-data-dir={tmp_path / 'chromium-profile'}", f"--virtual-time-budget={budget_ms}", "--dump-dom",
           path.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return lhtml.fromstring(proc.stdout)


def test_map_html_is_self_contained(pe):
    ws, folder = pe
    plan = load_plan_data(ws, folder)
    text = map_html(plan)
    # nothing fetched: no external script or stylesheet, no tile layer
    assert not re.search(r"<script[^>]+src=", text) and not re.search(r"<link[^>]+href=", text)
    assert "tile_layer_" not in text  # folium's tile layer variable
    assert "L.map(" in text and 'version="1.9.4"' in text  # the page's map, with Leaflet inline
    classes = drone_classes(plan)
    for d in plan.drones:
        assert f"flyaq-path {classes[d.name]}" in text
    assert "tile.openstreetmap.org" in map_html(plan, tiles="osm")


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install chromium)")
def test_map_renders_in_headless_chromium_without_errors(pe, tmp_path):
    ws, folder = pe
    plan = load_plan_data(ws, folder)
    _telemetry(plan, folder)
    grp = click.Group()
    register(grp)
    res = CliRunner().invoke(grp, ["map", str(folder), "-o", str(tmp_path / "map.html"), "--png",
                                   str(tmp_path / "map.png")])
    assert res.exit_code == 0, res.output
    page = tmp_path / "page.html"
    page.write_text(_with_collector((tmp_path / "map.html").read_text()))
    dom = _render(page, tmp_path)
    report = dom.xpath('//pre[@id="flyaq-errors"]')
    assert report, "the page never finished loading"
    assert report[0].text_content() == "[]", report[0].text_content()
    svg_paths = dom.xpath("//*[local-name()='svg']//*[local-name()='path']")
    for d in plan.drones:
        cls = drone_classes(plan)[d.name]
        mine = [p for p in svg_paths if cls in p.get("class", "").split()]
        planned = [p for p in mine if "flyaq-path" in p.get("class").split()]
        assert len(planned) == len(path_runs(d)), d.name
        assert all(p.get("d") and p.get("stroke") == d.colour for p in planned)
        assert any("flyaq-arrow" in p.get("class").split() for p in mine)
        assert len([p for p in mine if "flyaq-flown" in p.get("class").split()]) == 1
    assert len(dom.xpath("//*[contains(@class,'flyaq-nofly')]")) == len(plan.nofly)
    assert dom.xpath('//*[@id="flyaq-legend"]')
    labels = " ".join(dom.xpath("//*[contains(@class,'leaflet-control-layers')]//label//text()"))
    assert all(f"drone {d.name}" in labels for d in plan.drones)
    assert (tmp_path / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install chromium)")
def test_the_error_collector_sees_errors(tmp_path):
    # the render test would pass vacuously if the collector could not see an error
    page = tmp_path / "broken.html"
    page.write_text(f"<html><head>{COLLECTOR}</head><body><script>undefinedFunction();</script></body></html>")
    report = _render(page, tmp_path, 1000).xpath('//pre[@id="flyaq-errors"]')[0].text_content()
    assert "undefinedFunction" in report


def test_tracks_and_png(pe, tmp_path):
    ws, folder = pe
    plan = load_plan_data(ws, folder)
    _telemetry(plan, tmp_path)
    tracks = read_tracks(tmp_path)
    assert set(tracks) == {d.name for d in plan.drones}
    out = write_png(plan, tmp_path / "m.png", tracks)
    assert out.stat().st_size > 20000
    assert read_tracks(tmp_path / "nowhere") is None
