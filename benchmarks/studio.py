"""flyaq studio in headless Chromium: page load with the public event (target < 1 s) and the plan shown after the
Plan click (target < 2 s), medians of 5; saves screenshots of the editor and of the plan view to docs/images/.

Load: from navigation to the token URL until the studio has drawn the mission (``flyaqStudio.ready``). Plan: from
the click until the verdict, the plan table and every drone's paths are in the page (the transformation, the
checker and the JSON included; the timeline image loads after). Each plan replaces the plan folder, as a user
pressing Plan again does. Run: ``python benchmarks/studio.py``.
"""

import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--no-first-run"]
RUNS = 5


def _wait(page, expression, timeout=30.0):
    # polled from Python: the studio's CSP forbids the eval Playwright's wait_for_function uses
    deadline = time.monotonic() + timeout
    while not page.evaluate(expression):
        if time.monotonic() > deadline:
            raise TimeoutError(expression)
        time.sleep(0.005)


def main():
    import secrets

    from playwright.sync_api import sync_playwright

    from flyaq.studio.cli import serve_in_thread
    from flyaq.studio.session import Session

    if not Path(CHROMIUM).exists():
        print("skipped: no /usr/bin/chromium")
        return
    folder = Path(tempfile.mkdtemp(prefix="flyaq-bench-studio-"))
    shutil.copy(REPO / "examples" / "public_event" / "mission.xmi", folder / "mission.xmi")
    session = Session(folder, mission="mission.xmi")
    token = secrets.token_urlsafe(32)
    url, stop = serve_in_thread(session, token=token)
    loads, plans = [], []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 860})
            for k in range(RUNS + 1):  # the first of each is a warm-up (imports, Chromium's caches)
                t0 = time.perf_counter()
                page.goto(f"{url}?token={token}")
                _wait(page, "() => !!(window.flyaqStudio && window.flyaqStudio.ready)")
                load = time.perf_counter() - t0
                if k == 1:
                    page.screenshot(path=str(REPO / "docs" / "images" / "studio_editor.png"))
                t0 = time.perf_counter()
                page.click("#plan")
                _wait(page, "() => !!document.getElementById('verdict') && "
                            "document.querySelectorAll('path.flyaq-plan-path').length > 0 && "
                            "document.querySelectorAll('#plan-table tr').length > 1")
                plan = time.perf_counter() - t0
                if k:
                    loads.append(load)
                    plans.append(plan)
                if k == 1:
                    _wait(page, "() => document.getElementById('timeline').naturalWidth > 0")
                    page.evaluate("() => document.getElementById('plan-panel').scrollIntoView()")
                    page.screenshot(path=str(REPO / "docs" / "images" / "studio_plan.png"))
            browser.close()
    finally:
        stop()
        session.close()
        shutil.rmtree(folder, ignore_errors=True)
    print(f"{'case':<44} | {'median (s)':>10} | {'max (s)':>8} | target")
    print("-" * 80)
    for label, xs, target in (("page load, public event", loads, 1.0),
                              ("plan shown after the Plan click, public event", plans, 2.0)):
        med = statistics.median(xs)
        print(f"{label:<44} | {med:>10.3f} | {max(xs):>8.3f} | < {target:g} s {'met' if med < target else 'MISSED'}")
    print("screenshots: docs/images/studio_editor.png, docs/images/studio_plan.png")


if __name__ == "__main__":
    sys.exit(main())
