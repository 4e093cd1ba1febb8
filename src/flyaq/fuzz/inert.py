"""Evidence that a hostile string became active: files created where they must not be, template or entity markers
in outputs, generated scripts whose string literals were broken out of, outputs that no longer parse, escapes on
the terminal, and scripts run in the map page (headless Chromium).

Every function returns a list of one-line findings (empty: nothing seen); none of them shares code with the
writers it checks.

>>> terminal_findings("plan of [red]FZMARK[/red]", ("[red]FZMARK[/red]",))
[]
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

from lxml import etree
from lxml import html as lhtml

from .hostile import EVAL_MARKERS, PY_BREAKOUT_TARGET, RICH_MARKER, TERMINAL_ESCAPES

__all__ = ["CHROMIUM", "listing", "output_findings", "script_findings", "terminal_findings", "browser_findings"]

CHROMIUM = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium", shutil.which("chromium-browser"))
                 if p and os.path.exists(p)), None)
# read at most this much of one output file when looking for markers (a 5 MB name makes 50 MB files)
_SCAN_BYTES = 64 * 1024 * 1024


def listing(root) -> set[str]:
    """Every path under ``root`` (files, folders, symlinks), relative, without following symlinks."""
    root = Path(root)
    out = set()
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        rel = Path(dirpath).relative_to(root)
        for n in dirnames + filenames:
            out.add(str(rel / n))
    return out


def output_findings(folder) -> tuple[list[str], list[str]]:
    """(markers of evaluation in any file under ``folder``, JSON / XML outputs that do not parse)."""
    found, broken = [], []
    folder = Path(folder)
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=True)
    for path in sorted(p for p in folder.rglob("*") if p.is_file() and not p.is_symlink()):
        rel = path.relative_to(folder)
        with open(path, "rb") as fh:
            data = fh.read(_SCAN_BYTES)
        for marker in EVAL_MARKERS:
            if marker in data:
                found.append(f"{rel}: holds {marker.decode()} (a template, entity or external read was evaluated)")
        suffix = path.suffix.lower()
        try:
            if suffix in (".json", ".plan", ".geojson"):
                json.loads(data.decode("utf-8"))
            elif suffix in (".kml", ".xmi"):
                etree.fromstring(data, parser)
        except (ValueError, UnicodeDecodeError, etree.XMLSyntaxError) as exc:
            broken.append(f"{rel}: does not parse as {suffix[1:]} ({(str(exc) or type(exc).__name__)[:120]})")
    return found, broken


def script_findings(folder) -> list[str]:
    """Generated scripts that do not compile (a model string broke out of its literal) or that call a path only
    the Python break-out payload holds."""
    found = []
    for path in sorted(Path(folder).glob("scripts/*.py")):
        try:
            tree = ast.parse(path.read_bytes(), filename=str(path))
        except (SyntaxError, ValueError) as exc:
            found.append(f"scripts/{path.name}: does not compile ({type(exc).__name__}: {str(exc)[:100]})")
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                for arg in node.args:
                    if (isinstance(arg, ast.Constant) and isinstance(arg.value, str)
                            and arg.value.endswith("/" + PY_BREAKOUT_TARGET)):
                        found.append(f"scripts/{path.name}: a model string became code (line {node.lineno})")
    return found


def terminal_findings(text: str, planted) -> list[str]:
    """Escape characters, or rich markup interpreted, in what a command printed."""
    found = [f"terminal output holds {c!r}" for c in TERMINAL_ESCAPES if c in text]
    if any(RICH_MARKER in s for s in planted):
        for m in re.finditer(RICH_MARKER, text):
            if text[max(0, m.start() - 5):m.start()] != "[red]":
                found.append("console markup in a model string was interpreted ('[red]' vanished)")
                break
    return found


# Opens every tooltip and popup of every Leaflet map on the page (their HTML is built only when shown), then says so
# in the DOM. Hostile markup in a tooltip acts as soon as it is opened.
_OPENER = ("window.addEventListener('load',function(){setTimeout(function(){var n=0;"
           "for(var k in window){var v;try{v=window[k];}catch(e){continue;}"
           "if(v&&window.L&&v instanceof L.Map){v.eachLayer(function(l){"
           "try{if(l.getTooltip&&l.getTooltip()){l.openTooltip();n++;}}catch(e){}"
           "try{if(l.getPopup&&l.getPopup()){l.openPopup();n++;}}catch(e){}});}}"
           "var p=document.createElement('pre');p.id='flyaq-fuzz-opened';p.textContent=String(n);"
           "document.body.appendChild(p);},100);});")


def _with_opener(page: str) -> str:
    """The page with the opener script first in its head, before any Content-Security-Policy meta element: a
    policy given by a meta element governs only what comes after it, so the page's own policy still decides on every
    one of its scripts, and the opener runs under none."""
    script = f"<script>{_OPENER}</script>"
    if re.search(r"<head[^>]*>", page, re.I):
        return re.sub(r"(<head[^>]*>)", lambda m: m.group(1) + script, page, count=1, flags=re.I)
    return script + page


def _address_space_unlimited():
    # the fuzzer limits a variant's address space; Chromium reserves tens of GiB of it that it never uses
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (resource.getrlimit(resource.RLIMIT_AS)[1],) * 2)


def browser_findings(map_html, workdir, chromium=CHROMIUM, timeout=40) -> tuple[list[str], str]:
    """Open a copy of ``map_html`` in headless Chromium with every tooltip and popup opened; findings if a hostile
    script ran (the title became PWNED, or a JS template literal was evaluated), and a note on the check itself."""
    if chromium is None:
        return [], "no chromium"
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    page = workdir / "page.html"
    page.write_text(_with_opener(Path(map_html).read_text(encoding="utf-8", errors="replace")), encoding="utf-8")
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
           "--disable-dev-shm-usage", f"--user-data-dir={workdir / 'profile'}", "--virtual-time-budget=3000",
           "--dump-dom", page.as_uri()]
    try:
        proc = subprocess.run(cmd, capture_output=True, timeout=timeout, stdin=subprocess.DEVNULL,
                              preexec_fn=_address_space_unlimited)
    except subprocess.TimeoutExpired:
        return [], "chromium timed out"
    if proc.returncode != 0 or not proc.stdout.strip():
        return [], f"chromium exit {proc.returncode}"
    dom = lhtml.fromstring(proc.stdout)
    found = []
    titles = [t.text_content() for t in dom.iter("title")]
    if any("PWNED" in t for t in titles):
        found.append("map.html: a model string ran as script in Chromium (document.title = PWNED)")
    if b"FZJSEVAL" in proc.stdout:
        found.append("map.html: a model string was evaluated as a JavaScript template literal")
    opened = dom.xpath('//pre[@id="flyaq-fuzz-opened"]')
    note = f"chromium: {opened[0].text_content()} tooltips/popups opened" if opened else "chromium: opener blocked"
    return found, note
