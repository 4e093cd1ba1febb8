"""The static map's legend is placed once (flyaq.export.staticmap pins matplotlib's ``loc="best"`` choice), and the
PNG is byte for byte the one matplotlib's own search, run at every measure and draw, gives."""

import io

import pytest
from matplotlib.figure import Figure

from flyaq.export import load_plan_data, staticmap
from flyaq.workspace import Workspace


def _searched_every_time(monkeypatch):
    """write_png as it was: the legend's best place searched by matplotlib whenever it is measured or drawn."""
    monkeypatch.setattr(staticmap, "_layout_loc", lambda fig, ax, legend: None)
    monkeypatch.setattr(staticmap, "_pin_legend", lambda fig, legend, dpi: None)


def test_the_public_event_map_is_the_png_of_matplotlibs_own_search(example_plans, tmp_path, monkeypatch):
    plan = load_plan_data(Workspace(), example_plans("public_event"))
    pinned = staticmap.write_png(plan, tmp_path / "pinned.png").read_bytes()
    _searched_every_time(monkeypatch)
    searched = staticmap.write_png(plan, tmp_path / "searched.png").read_bytes()
    assert pinned == searched


def _figure(labels, seed_lines):
    fig = Figure(figsize=(9, 7))
    ax = fig.add_subplot(1, 1, 1)
    for k in range(labels):
        # lines crowding the upper right and the left: "best" is not the first candidate
        xs = [0.0, 0.5, 1.0] if k < seed_lines else [0.0, 0.1]
        ys = [1.0 - 0.01 * k, 0.9, 1.0] if k < seed_lines else [0.5, 0.5 + 0.001 * k]
        ax.plot(xs, ys, label=f"line {k}")
    ax.legend(loc="best", fontsize=7)
    return fig, ax


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


@pytest.mark.parametrize("labels", [12, 160])  # a legend inside the axes, and one taller than them
def test_pinned_legend_draws_the_pixels_of_the_search(labels):
    fig, ax = _figure(labels, seed_lines=8)
    staticmap._layout_loc(fig, ax, ax.get_legend())
    fig.tight_layout()
    staticmap._pin_legend(fig, ax.get_legend(), 110)
    pinned = _png(fig)
    fig, ax = _figure(labels, seed_lines=8)
    fig.tight_layout()
    assert pinned == _png(fig)
