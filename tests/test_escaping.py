"""flyaq.escaping: each output context's helper keeps hostile strings data (and its doctests hold)."""

import doctest
import json
import re

import pytest
from lxml import html as lhtml
from rich.console import Console

import flyaq.escaping as esc
from flyaq.escaping import (RESERVED, SLUG_LENGTH, file_slug, file_slugs, html_attr, html_text, js_string,
                            plot_text, script_json, terminal_text)

HOSTILE = ["{{ 6*7 }}", "</script><script>x()</script>", "<img src=x onerror=\"x()\">", "${x()}", "../../x",
           "/tmp/abs", "[red]x[/red]", "\x1b[31mx", "\u009b31m", "it's \"q\" \\", "\u2028\u2029", "<!--", "&amp;",
           "x" * 10_000, "", "\u202eevil", "CON", "class", "1abc", "Δρόνος"]


def test_doctests():
    assert doctest.testmod(esc).failed == 0


@pytest.mark.parametrize("s", HOSTILE)
def test_html_text_and_attr_round_trip_through_an_html_parser(s):
    page = lhtml.fromstring(f"<div><p title=\"{html_attr(s)}\" data-x='{html_attr(s)}'>{html_text(s)}</p></div>")
    p = page.find("p")
    if "\x1b" not in s:  # lxml's parser drops controls XML cannot hold; the escaping itself keeps them
        assert p.text_content() == s and p.get("title") == s and p.get("data-x") == s
    assert len(page) == 1 and list(p) == []  # no element came from the string


@pytest.mark.parametrize("s", HOSTILE)
def test_js_string_and_script_json_cannot_close_a_script(s):
    lit = js_string(s)
    assert json.loads(lit) == s
    assert not re.search(r"[<>&\u2028\u2029]", lit)
    doc = script_json({"k": [s, {"n": s}]})
    assert json.loads(doc) == {"k": [s, {"n": s}]} and "</" not in doc and "<!--" not in doc


@pytest.mark.parametrize("s", HOSTILE)
def test_terminal_text_prints_the_name_itself_with_controls_visible(s):
    console = Console(record=True, width=20_000, color_system=None)
    console.print(terminal_text(s), soft_wrap=True)
    shown = console.export_text().rstrip("\n")
    assert shown == esc.visible_controls(s)
    assert "\x1b" not in shown and "\u009b" not in shown and "\u202e" not in shown
    assert terminal_text(s, markup=False) == esc.visible_controls(s)


@pytest.mark.parametrize("s", ["$x^2$", "$\\nosuchcommand{x}$", "a\\$b$ $", "${x}${y}", "$$"])
def test_plot_text_is_never_mathtext_and_draws(s, tmp_path):
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure()
    t = fig.add_subplot(1, 1, 1).set_title(plot_text(s))
    fig.savefig(tmp_path / "t.png")  # a mathtext parse error would raise here
    assert not t._preprocess_math(t.get_text())[1]  # drawn as plain text
    assert t._preprocess_math(t.get_text())[0] == s


def test_file_slugs_are_safe_bounded_unique_and_deterministic():
    slugs, renamed = file_slugs(HOSTILE)
    assert len(set(slugs)) == len(slugs)
    for s in slugs:
        assert re.fullmatch(r"[a-z_][a-z0-9_]*", s) and len(s) <= SLUG_LENGTH + 4
        assert s.rstrip("_") not in RESERVED or s.endswith("_")
        assert s not in RESERVED and s not in ("", ".", "..")
    assert file_slugs(HOSTILE) == (slugs, renamed)  # same names, same slugs
    assert dict(zip(HOSTILE, slugs))["CON"] == "con_" and dict(zip(HOSTILE, slugs))["class"] == "class_"
    # collisions after slugging: suffixes in model order, each reported
    assert file_slugs(["d1", "D1", "d-1", "d1"]) == (["d1", "d1_2", "d_1", "d1_3"], [("D1", "d1_2"), ("d1", "d1_3")])
    taken = {"x"}
    assert file_slug("../../x", taken) == "x_2" and taken == {"x", "x_2"}
