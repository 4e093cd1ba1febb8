"""``flyaq map --png``: the map of :mod:`flyaq.export.mapview` drawn statically with matplotlib, for reports.

Same layers (task zones, no-fly zones in red, obstacles shaded by height with their heights written, homes, each
drone's path in its colour with direction arrows, photo points, flown tracks when given) on a local metric
aspect (longitude scaled by cos(latitude)), with a legend.

>>> write_png(plan, "map.png")        # doctest: +SKIP
"""

from __future__ import annotations

import io
import math
from pathlib import Path

from ..escaping import plot_text
from ..resources import atomic_write
from . import png_metadata
from .plan import path_runs, photo_points

__all__ = ["draw_map", "write_png"]


def draw_map(plan, ax, tracks=None):
    from matplotlib.patches import Polygon as MplPolygon

    lat0 = plan.drones[0].home[1] if plan.drones else 0.0
    ax.set_aspect(1.0 / max(0.05, math.cos(math.radians(lat0))))
    for z in plan.tasks:
        xy = [(c[0], c[1]) for c in z.coords]
        if z.kind in ("polygon", "volume"):
            ax.add_patch(MplPolygon(xy, closed=True, facecolor="#2ca02c", alpha=0.15, edgecolor="#2ca02c", lw=1.5))
        elif z.kind == "line":
            ax.plot(*zip(*xy), color="#2ca02c", lw=6, alpha=0.3, solid_capstyle="round")
        else:
            ax.plot(*xy[0], "s", color="#2ca02c", ms=10, alpha=0.5)
        cx = sum(p[0] for p in xy) / len(xy)
        cy = sum(p[1] for p in xy) / len(xy)
        ax.annotate(plot_text(z.name), (cx, cy), fontsize=8, color="#1a6b1a", ha="center", va="center", alpha=0.8)
    for z in plan.nofly:
        ax.add_patch(MplPolygon([(c[0], c[1]) for c in z.coords], closed=True, facecolor="#d62728", alpha=0.35,
                                edgecolor="#d62728", lw=1.5))
    top = max((o.height or 0.0 for o in plan.obstacles), default=1.0) or 1.0
    for z in plan.obstacles:
        xy = [(c[0], c[1]) for c in z.coords]
        ax.add_patch(MplPolygon(xy, closed=True, facecolor="#444", alpha=0.3 + 0.5 * (z.height or 0.0) / top,
                                edgecolor="#222", lw=1))
        ax.annotate(f"{z.height:g} m", (sum(p[0] for p in xy) / len(xy), sum(p[1] for p in xy) / len(xy)),
                    fontsize=7, color="#fff", ha="center", va="center")
    for d in plan.drones:
        first = True
        for run in path_runs(d):
            xs, ys = [c[0] for c in run.coords], [c[1] for c in run.coords]
            ax.plot(xs, ys, color=d.colour, lw=1.6 if run.phase == "task" else 1.2,
                    ls="-" if run.phase == "task" else "--", label=f"drone {plot_text(d.name)}" if first else None, zorder=3)
            first = False
            step = max(1, (len(xs) - 1) // 6)
            for k in range(0, len(xs) - 1, step):
                if (xs[k], ys[k]) != (xs[k + 1], ys[k + 1]):
                    ax.annotate("", xy=((xs[k] + xs[k + 1]) / 2 + (xs[k + 1] - xs[k]) * 0.01,
                                        (ys[k] + ys[k + 1]) / 2 + (ys[k + 1] - ys[k]) * 0.01),
                                xytext=((xs[k] + xs[k + 1]) / 2, (ys[k] + ys[k + 1]) / 2),
                                arrowprops=dict(arrowstyle="-|>", color=d.colour, lw=1, mutation_scale=10), zorder=4)
        shots = photo_points(d)
        if shots:
            ax.scatter([p.position[0] for p in shots], [p.position[1] for p in shots], s=7, facecolor="white",
                       edgecolor=d.colour, lw=0.8, zorder=5)
        ax.plot(d.home[0], d.home[1], "o", ms=8, mfc=d.colour, mec="black", zorder=6)
        if tracks and d.name in tracks:
            tr = tracks[d.name]
            ax.plot([p[1] for p in tr], [p[2] for p in tr], color="black", lw=0.9, ls=":", zorder=4,
                    label=f"drone {plot_text(d.name)} flown")
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles, _ = ax.get_legend_handles_labels()
    handles += [Patch(facecolor="#2ca02c", alpha=0.3, label="task zone"),
                Patch(facecolor="#d62728", alpha=0.5, label="no-fly zone"),
                Patch(facecolor="#444", alpha=0.6, label="obstacle (height)"),
                Line2D([], [], color="#333", ls="--", label="entering / leaving"),
                Line2D([], [], ls="", marker="o", mfc="white", mec="#333", ms=4, label="photo point")]
    ax.legend(handles=handles, loc="best", fontsize=7, framealpha=0.9)
    ax.set_xlabel("longitude (°)")
    ax.set_ylabel("latitude (°)")
    ax.ticklabel_format(useOffset=False)
    ax.tick_params(labelsize=7)
    from .altitudes import ground_note

    ax.set_title(f"{plot_text(plan.mission_name)}: planned paths\n{plot_text(ground_note(plan))}", fontsize=10)
    ax.grid(alpha=0.2)


def _layout_loc(fig, ax, legend) -> None:
    """For the tight layout, a fixed legend location instead of the search for the best one, when the legend fits
    inside the axes: then every location matplotlib considers lies inside them and the layout (the axes and what
    sticks out of them) is the same whichever is chosen. A legend taller or wider than the axes keeps the search."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if legend is None:
        return
    renderer = FigureCanvasAgg(fig).get_renderer()
    legend.set_loc("upper right")
    box, axes = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
    if not (axes.x0 <= box.x0 and box.x1 <= axes.x1 and axes.y0 <= box.y0 and box.y1 <= axes.y1):
        legend.set_loc("best")


def _pin_legend(fig, legend, dpi) -> None:
    """Replace the legend's ``loc="best"`` (as :func:`draw_map` makes it) by the location matplotlib's search chooses
    in the final layout at ``dpi``.

    matplotlib searches the best place (every vertex of every path against ten candidate boxes) each time the
    legend is measured or drawn: five times per PNG, most of the time of a large plan's map. Searched once here,
    in the layout and at the resolution ``savefig`` draws, the legend lands on the same pixels."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # the canvas savefig draws a PNG with

    if legend is None:
        return
    legend.set_loc("best")
    saved = fig.dpi
    try:
        fig.dpi = dpi
        renderer = FigureCanvasAgg(fig).get_renderer()
        best = legend.get_window_extent(renderer).bounds[:2]
        for code in range(1, 11):  # matplotlib's candidates, in the order its search prefers them on a tie
            legend.set_loc(code)
            if legend.get_window_extent(renderer).bounds[:2] == best:
                return
        legend.set_loc("best")  # no fixed location gives that place (not expected): keep matplotlib's search
    finally:
        fig.dpi = saved


def write_png(plan, path, tracks=None, *, dpi: int = 110) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 7))
    ax = fig.add_subplot(1, 1, 1)
    draw_map(plan, ax, tracks)
    legend = ax.get_legend()
    _layout_loc(fig, ax, legend)
    fig.tight_layout()
    _pin_legend(fig, legend, dpi)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata=png_metadata(plan))
    path = Path(path)
    atomic_write(path, buf.getvalue())
    return path
