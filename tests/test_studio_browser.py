"""flyaq studio end to end in Debian's Chromium (Playwright for Python, no browser download): the public event
rebuilt from an empty mission by drawing on the map and typing, saved and compared with the bundled file; the
solar extension's attribute edited in its generated form; Plan (one path per drone phase, toggles, hover, verdict,
table, timeline) and Watch (replay with slider and play); hostile names run no script."""

import shutil
import time
from pathlib import Path

import pytest

from flyaq.studio.cli import serve_in_thread
from flyaq.studio.session import Session
from flyaq.workspace import Workspace

from helpers import EXAMPLES
from helpers import SOLAR
from helpers.studio import TOKEN, model_diff

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--no-first-run"]
PWN = ["</script><script>window.__pwned=1;console.log('pwned')</script>",
       "<img src=x onerror=\"window.__pwned=1;console.log('pwned')\">", "${window.__pwned=1}${console.log('pwned')}"]

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="no /usr/bin/chromium")


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def wait_js(page, expression, timeout=20.0):
    """Poll ``expression`` (a function source) from Python: Playwright's wait_for_function evaluates it with eval
    inside the page, which the studio's Content-Security-Policy rightly forbids."""
    deadline = time.monotonic() + timeout
    while not page.evaluate(expression):
        assert time.monotonic() < deadline, f"timed out waiting for {expression}"
        page.wait_for_timeout(50)


class Studio:
    """A studio served on a free loopback port by uvicorn in a thread, and a page opened at its token URL."""

    def __init__(self, browser, folder, mission, extensions=()):
        self.session = Session(folder, mission=mission, extension_dirs=extensions)
        self.url, self.stop = serve_in_thread(self.session, token=TOKEN)
        self.context = browser.new_context(viewport={"width": 1400, "height": 900})
        self.page = self.context.new_page()
        self.console, self.errors = [], []
        self.page.on("console", lambda m: self.console.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(f"{self.url}?token={TOKEN}")
        wait_js(self.page, "() => !!(window.flyaqStudio && window.flyaqStudio.ready)")

    def close(self):
        self.context.close()
        self.stop()
        self.session.close()

    # -- driving the page -------------------------------------------------------------------------------------
    def edited(self, action, path="/api/edit"):
        with self.page.expect_response(lambda r: path in r.url, timeout=20000) as response:
            action()
        assert response.value.ok, response.value.text()
        self.page.wait_for_timeout(30)

    def type_field(self, feature, value):
        field = self.page.locator(f'#props input[data-feature="{feature}"]')
        field.fill(str(value))
        self.edited(lambda: field.press("Tab"))

    def select(self, eid):
        self.page.click(f'#tree span[data-id="{eid}"]')

    def type_coordinates(self, rows):
        self.page.fill("#coords", "\n".join(" ".join(repr(float(v)) for v in r) for r in rows))
        self.edited(lambda: self.page.click("#apply-coords"))

    def click_map(self, lonlat):
        box = self.page.locator("#map").bounding_box()
        p = self.page.evaluate("ll => window.flyaqStudio.map.latLngToContainerPoint([ll[1], ll[0]])", list(lonlat))
        self.page.mouse.click(box["x"] + p["x"], box["y"] + p["y"])
        self.page.wait_for_timeout(40)

    def draw(self, tool, points, close):
        """Click ``points`` on the map with ``tool``; a polygon is closed on its first vertex, a line ended by
        clicking its last vertex again."""
        self.page.evaluate("""pts => window.flyaqStudio.map.fitBounds(pts.map(p => [p[1], p[0]]),
                                                          {maxZoom: 19, padding: [120, 120]})""", [list(p) for p in points])
        self.page.wait_for_timeout(100)
        self.page.click(f"#tool-{tool}")
        for p in points[:-1]:
            self.click_map(p)

        def finish():
            self.click_map(points[-1])
            if len(points) > 1:
                self.click_map(points[0] if close else points[-1])
        self.edited(finish)

    def drag_edge(self, a, b):
        def centre(eid):
            box = self.page.locator(f'#graph-svg g.node[data-id="{eid}"]').bounding_box()
            return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2

        (ax, ay), (bx, by) = centre(a), centre(b)

        def drag():
            self.page.mouse.move(ax, ay)
            self.page.mouse.down()
            self.page.mouse.move((ax + bx) / 2, (ay + by) / 2, steps=3)
            self.page.mouse.move(bx, by, steps=3)
            self.page.mouse.up()
        self.edited(drag)


def _coords(seq):
    return [(c.longitude, c.latitude, c.altitude) for c in seq]


@pytest.mark.slow
def test_rebuild_the_public_event_by_drawing_and_typing(browser, tmp_path):
    ref = Workspace().load_mission(EXAMPLES / "public_event" / "mission.xmi")
    st = Studio(browser, tmp_path, "rebuilt.xmi")
    try:
        page = st.page
        st.type_field("name", "public_event")
        st.select("/swarm")
        st.edited(lambda: page.click('#props button[data-add="models"]'))
        m = ref.swarm.models[0]
        for f in ("name", "maxSideLength", "cruiseSpeed", "climbRate", "endurance"):
            st.type_field(f, getattr(m, f))
        st.type_field("capabilities", " ".join(m.capabilities))
        for d in ref.swarm.drones:  # drawn a little off, then typed exactly
            st.draw("drone", [(d.home.longitude + 2e-5, d.home.latitude + 1e-5)], False)
            st.type_coordinates(_coords([d.home]))
        assert [d["attrs"]["name"] for i, d in st.session.state()["model"]["elements"].items()
                if d["class"] == "mml!Drone"] == ["d1", "d2", "d3"]
        for z in ref.context.noFlyZones:
            st.draw("nofly", [c[:2] for c in _coords(z.base.vertices)], True)
            st.type_coordinates(_coords(z.base.vertices))
        obstacle = ref.context.obstacles[0]
        page.fill("#height", "30")
        st.draw("obstacle", [c[:2] for c in _coords(obstacle.volume.base.vertices)], True)
        st.type_field("name", obstacle.name)
        st.type_coordinates(_coords(obstacle.volume.base.vertices))
        page.select_option("#node-class", "mml!InitialTask")
        st.edited(lambda: page.click("#add-node"))
        st.type_field("name", "start")
        pgt, rt = ref.graph.tasks[1], ref.graph.tasks[2]
        page.select_option("#task-class", "monitoring!PhotoGridTask")
        page.select_option("#task-shape", "Polygon")
        st.draw("task", [c[:2] for c in _coords(pgt.zone.vertices)], True)
        st.type_field("name", "PGT")
        st.type_field("gridSize", 10)
        st.type_field("altitude", 25)
        for k in (0, 1):
            st.edited(lambda: page.check(f'#props div[data-feature="drones"] input[value="/swarm/drones.{k}"]'))
        st.type_coordinates(_coords(pgt.zone.vertices))
        page.select_option("#task-class", "monitoring!RoadTask")
        page.select_option("#task-shape", "Line")
        st.draw("task", [c[:2] for c in _coords(rt.zone.coordinates)], False)
        st.type_field("name", "RT")
        st.type_field("photoDistance", 200)
        st.edited(lambda: page.check('#props div[data-feature="drones"] input[value="/swarm/drones.2"]'))
        st.type_coordinates(_coords(rt.zone.coordinates))
        page.select_option("#node-class", "mml!FinalTask")
        st.edited(lambda: page.click("#add-node"))
        st.type_field("name", "end")
        for a, b in ((0, 1), (0, 2), (1, 3), (2, 3)):
            st.drag_edge(f"/graph/tasks.{a}", f"/graph/tasks.{b}")
        assert page.inner_text("#problem-count") == "(none)", page.inner_text("#problems")
        st.edited(lambda: page.click("#save"), "/api/save")
        rebuilt = Workspace().load_mission(tmp_path / "rebuilt.xmi")
        assert model_diff(ref, rebuilt) is None
        assert not st.errors and not [c for c in st.console if "Content Security Policy" in c], st.console
    finally:
        st.close()


def test_the_solar_extension_attribute_in_its_generated_form(browser, tmp_path):
    shutil.copy(SOLAR / "mission.xmi", tmp_path / "solar.xmi")
    st = Studio(browser, tmp_path, "solar.xmi", (SOLAR,))
    try:
        elements = st.session.state()["model"]["elements"]
        tid = next(i for i, e in elements.items() if e["class"] == "solar!PanelInspectionTask")
        st.select(tid)
        assert st.page.locator('#props input[data-feature="rowSpacing"]').count() == 1
        assert st.page.locator('#props [data-feature="hotspot"]').count() == 1
        st.type_field("rowSpacing", 4.5)
        st.page.once("dialog", lambda d: d.dismiss())  # no native dialog is ever used
        st.edited(lambda: st.page.click("#save"), "/api/save")
        saved = Workspace(extension_dirs=(SOLAR,)).load_mission(tmp_path / "solar.xmi")
        assert next(t for t in saved.graph.tasks if t.eClass.name == "PanelInspectionTask").rowSpacing == 4.5
        assert not st.errors, st.errors
    finally:
        st.close()


@pytest.mark.slow
def test_plan_one_path_per_drone_phase_then_replay_the_flight(browser, tmp_path):
    from flyaq.export.plan import load_plan_data, path_runs
    from flyaq.planfolder import plan_digest, csv_stamp

    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", tmp_path / "pe.xmi")
    st = Studio(browser, tmp_path, "pe.xmi")
    try:
        page = st.page
        page.click("#plan")
        page.wait_for_selector("#verdict", timeout=30000)
        assert page.inner_text("#verdict").startswith("plan is safe")
        data = load_plan_data(Workspace(), tmp_path / "public_event-plan")
        runs = [len(path_runs(d)) for d in data.drones]
        assert page.locator("path.flyaq-plan-path").count() == sum(runs)
        for k, n in enumerate(runs):
            assert page.locator(f"path.flyaq-plan-path.flyaq-plan-drone-{k}").count() == n
        assert page.locator("#plan-table tr").count() == 4
        wait_js(page, "() => document.getElementById('timeline').naturalWidth > 0")
        page.uncheck('#plan-toggles input[data-drone="d1"]')
        assert page.locator("path.flyaq-plan-drone-0").count() == 0
        page.check('#plan-toggles input[data-drone="d1"]')
        # hover a task path: its altitude and time
        run = next(r for r in path_runs(data.drones[2]) if r.phase == "task")
        a, b = run.coords[1], run.coords[2]
        box = page.locator("#map").bounding_box()
        p = page.evaluate("ll => window.flyaqStudio.map.latLngToContainerPoint(ll)",
                          [(a[1] + b[1]) / 2, (a[0] + b[0]) / 2])
        page.evaluate("() => window.flyaqStudio.map.setZoom(window.flyaqStudio.map.getZoom())")
        page.mouse.move(box["x"] + p["x"], box["y"] + p["y"])
        page.mouse.move(box["x"] + p["x"] + 1, box["y"] + p["y"])
        tip = page.locator(".leaflet-tooltip").last
        tip.wait_for(timeout=5000)
        assert "drone d3" in tip.inner_text() and "altitude 25.0 m" in tip.inner_text()
        # a recorded flight, along the plan's segments, stamped with this plan's digest
        rows = ["time,drone,latitude,longitude,altitude,heading,groundspeed,mode,armed,battery"]
        for d in data.drones:
            for s in d.segments:
                rows.append(f"{s.end},{d.name},{s.to[1]},{s.to[0]},{s.to[2]},0,5,AUTO,1,{90 - s.end / 20:.1f}")
        (tmp_path / "public_event-plan" / "telemetry.csv").write_text(
            csv_stamp(plan_digest(tmp_path / "public_event-plan")) + "\n".join(rows) + "\n")
        page.click("#watch")
        page.wait_for_selector("#watch-slider")
        assert page.locator("path.flyaq-watch-drone").count() == 3
        start = page.evaluate("() => document.querySelector('path.flyaq-watch-0').getAttribute('d')")
        page.evaluate("() => { var s = document.getElementById('watch-slider'); s.value = String(s.max / 2);"
                      " s.dispatchEvent(new Event('input')); }")
        assert page.evaluate("() => document.querySelector('path.flyaq-watch-0').getAttribute('d')") != start
        t_mid = float(page.inner_text("#watch-time").split("=")[1].split()[0])
        page.select_option("#watch-speed", "100")
        page.click("#watch-play")
        page.wait_for_timeout(600)
        page.click("#watch-play")
        assert float(page.inner_text("#watch-time").split("=")[1].split()[0]) > t_mid + 10
        assert "d1 \u00b7 AUTO" in page.inner_text("#watch-state")
        assert not st.errors, st.errors
    finally:
        st.close()


def test_hostile_names_run_no_script(browser, tmp_path):
    ws = Workspace()
    m = ws.load_mission(EXAMPLES / "public_event" / "mission.xmi")
    m.name = PWN[0]
    for d, n in zip(m.swarm.drones, PWN):
        d.name = n
    m.swarm.models[0].name = PWN[2]
    m.graph.tasks[1].name, m.graph.tasks[2].name = PWN[1], PWN[0]
    m.context.noFlyZones[0].name, m.context.obstacles[0].name = PWN[1], PWN[2]
    ws.models.save(m, tmp_path / "hostile.xmi")
    st = Studio(browser, tmp_path, "hostile.xmi")
    try:
        page = st.page
        for eid in ("/", "/swarm/drones.0", "/graph/tasks.1", "/context/noFlyZones.0", "/graph/tasks.0"):
            st.select(eid)
        st.type_field("name", PWN[1] + "x")  # a hostile name typed in the form
        page.click("#plan")
        page.wait_for_selector("#verdict", timeout=30000)
        page.wait_for_timeout(300)
        assert page.evaluate("typeof window.__pwned") == "undefined"
        assert not any("pwned" in c for c in st.console), st.console
        assert page.locator('img[src="x"]').count() == 0 and not st.errors, st.errors
        assert not [c for c in st.console if "Content Security Policy" in c], st.console
        tree = page.inner_text("#tree")
        assert all(n in tree for n in PWN), tree
        assert PWN[0] in page.inner_text("#plan-table") and PWN[1] + "x" in page.text_content("#graph")
        page.evaluate("""() => { window.flyaqStudio.map.eachLayer(function (l) {
            if (l.getTooltip && l.getTooltip()) { l.openTooltip(); } }); }""")
        page.wait_for_timeout(100)
        assert page.evaluate("typeof window.__pwned") == "undefined" and page.locator('img[src="x"]').count() == 0
        tips = page.evaluate("() => Array.from(document.querySelectorAll('.leaflet-tooltip')).map(t => t.textContent)")
        assert any(PWN[1] in t for t in tips), tips
    finally:
        st.close()


@pytest.mark.slow
def test_live_view_follows_a_real_flyaq_simulate(browser, tmp_path):
    """Live on, then `flyaq simulate` of the planned public event at 40x (about 17 s): the three markers move as
    the run goes, mode and battery show as text, events arrive, and the feed ends with the run."""
    import subprocess
    import sys

    from flyaq.check.telemetry import read_telemetry

    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", tmp_path / "pe.xmi")
    st = Studio(browser, tmp_path, "pe.xmi")
    run = None
    try:
        page = st.page
        page.click("#plan")
        page.wait_for_selector("#verdict", timeout=30000)
        page.click("#watch")  # nothing flown yet: the Watch view opens with its Live toggle
        page.click("#live")
        assert "waiting" in page.inner_text("#live-status")
        plan = tmp_path / "public_event-plan"
        run = subprocess.Popen([sys.executable, "-m", "flyaq", "simulate", str(plan), "--speedup", "40", "--quiet"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wait_js(page, "() => document.querySelectorAll('path.flyaq-live-drone').length === 3", timeout=30)
        moves = "() => Object.values(window.flyaqStudio.live.drones).map(d => d.moves)"
        away = "() => Object.values(window.flyaqStudio.live.drones).map(d => d.away)"
        wait_js(page, "() => Object.values(window.flyaqStudio.live.drones).some(d => d.away > 1e-4)", timeout=30)
        assert run.poll() is None  # still flying: a marker moved (> ~10 m) during the run, not from a finished file
        assert "d1 \u00b7 " in page.inner_text("#live-state") and "battery" in page.inner_text("#live-state")
        wait_js(page, "() => document.getElementById('live-status').textContent === 'the run ended'", timeout=60)
        assert run.wait(30) == 0, run.stderr.read().decode()[-2000:]
        assert min(page.evaluate(moves)) > 20 and min(page.evaluate(away)) > 1e-4  # every marker travelled
        last = read_telemetry(plan / "telemetry.csv")["d1"].lonlatalt[-1]
        shown = page.evaluate("() => window.flyaqStudio.live.drones.d1.marker.getLatLng()")
        assert abs(shown["lat"] - float(last[1])) < 1e-7 and abs(shown["lng"] - float(last[0])) < 1e-7
        assert "mission complete" in page.inner_text("#live-events")
        assert page.inner_text("#live") == "Live" and not st.errors, st.errors
    finally:
        if run is not None and run.poll() is None:
            run.terminate()
            run.wait(30)
        st.close()
