"""``flyaq timeline``: a Gantt chart per drone over time from the plan's estimated times (:mod:`flyaq.summary`,
message waits included), and with ``--telemetry`` the flown times beside them.

Each QBL segment is put in a category: take-off, approach (entering a task), the task itself, waiting for
messages (a Hover on done messages, FLYAQ paper Definition 6), return (leaving), landing, and ground: the time a
drone spends landed in the middle of its mission, between a landing and the next take-off (a sortie's battery
swap, a wait on the ground for a message before a later task, the wait of a take-off for its swap), which is
neither task time nor a wait in the air (it costs no battery). Flown bars come from
``events.csv`` ``state`` events (the runtime logs "STATE (task T)" on entering each state; the state's outgoing
segment gives the category), or, without events, from the armed span of ``telemetry.csv``. Flown times start at
the first flown state of any drone (or the first armed sample), so drones keep their relative offsets.

>>> bars = planned_bars(plan); write_timeline(plan, "timeline.png")     # doctest: +SKIP
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

from ..errors import FlyaqError
from ..escaping import plot_text
from ..resources import atomic_write
from . import png_metadata

__all__ = ["Bar", "planned_bars", "flown_bars", "write_timeline", "CATEGORY_COLOURS"]

CATEGORY_COLOURS = {"take-off": "#4d4d4d", "approach": "#9ecae1", "task": "#3182bd", "waiting": "#fdae6b",
                    "return": "#c7e9c0", "landing": "#31a354", "ground": "#a6761d"}
_LABELLED = {"task": "white", "waiting": "black", "ground": "white"}  # categories whose bars carry their label


@dataclass
class Bar:
    drone: str
    category: str
    label: str
    start: float
    end: float


def _category(seg, landed=False):
    """(category, label) of one segment; ``landed``: the drone is on the ground (after a landing, before the next
    take-off)."""
    if landed:
        if seg.messages:
            return "ground", "landed: wait " + ", ".join(seg.messages)
        return "ground", "battery swap" if seg.op == "Hover" else "landed"
    if seg.op == "TakeOff":
        return "take-off", "take-off"
    if seg.op == "Land":
        return "landing", "landing"
    if seg.op == "Hover" and seg.messages:
        return "waiting", "wait " + ", ".join(seg.messages)
    if seg.phase == "leaving" and not seg.task:
        return "return", "return"
    if seg.phase == "entering":
        return ("approach", f"approach {seg.task}") if seg.task else ("approach", "climb")
    return "task", seg.task or "task"


def _merge(bars):
    out = []
    for b in bars:
        if out and out[-1].drone == b.drone and out[-1].label == b.label and abs(out[-1].end - b.start) < 1e-6:
            out[-1].end = b.end
        else:
            out.append(b)
    return out


def _pieces(segments):
    """(segment, [(category, label, start offset, end offset or None)]) for each segment in flight order: a
    segment between a Land and the next TakeOff (or before the first) is ground time; a TakeOff's wait (for its
    battery swap, for its scheduled take-off) is ground time before its climb (offsets from the segment's start;
    None: its end)."""
    landed = True  # a drone starts on the ground: what it does before its first take-off is ground time too
    for seg in segments:
        if seg.op == "TakeOff":
            climb = _category(seg)
            if seg.wait > 0.0:
                yield seg, [("ground", "battery swap", 0.0, seg.wait), (*climb, seg.wait, None)]
            else:
                yield seg, [(*climb, 0.0, None)]
            landed = False
            continue
        yield seg, [(*_category(seg, landed), 0.0, None)]
        landed = landed or seg.op == "Land"


def planned_bars(plan) -> list[Bar]:
    """The bars of every drone's estimated timeline, in flight order, equal neighbours merged."""
    bars = []
    for d in plan.drones:
        for seg, parts in _pieces(d.segments):
            for cat, label, a, b in parts:
                start, end = seg.start + a, seg.end if b is None else seg.start + b
                if end > start:
                    bars.append(Bar(d.name, cat, label, start, end))
    return _merge(bars)


def flown_bars(plan, folder) -> list[Bar]:
    """Bars of what was flown, from ``folder/events.csv`` and ``folder/telemetry.csv`` (see the module doc)."""
    from ..check.telemetry import read_events, read_telemetry

    folder = Path(folder)
    if not (folder / "telemetry.csv").is_file() and not (folder / "events.csv").is_file():
        raise FlyaqError(f"{folder}: no telemetry.csv or events.csv to draw flown times from")
    events = read_events(folder / "events.csv") if (folder / "events.csv").is_file() else []
    tracks = read_telemetry(folder / "telemetry.csv") if (folder / "telemetry.csv").is_file() else {}
    states = [e for e in events if e["kind"] == "state" and e["time"] is not None]
    by_state = {d.name: {s.state: (s, parts) for s, parts in _pieces(d.segments)} for d in plan.drones}
    if states:
        t0 = min(e["time"] for e in states)
    else:
        armed = [float(tr.t[i]) for tr in tracks.values() for i in range(len(tr.t)) if tr.armed[i]]
        starts = armed or [float(tr.t[0]) for tr in tracks.values() if len(tr.t)]
        if not starts:
            raise FlyaqError(f"{folder}: the telemetry holds no samples")
        t0 = min(starts)
    bars = []
    for d in plan.drones:
        mine = sorted((e for e in states if e["drone"] == d.name), key=lambda e: e["time"])
        if mine:
            end_t = float(tracks[d.name].t[-1]) if d.name in tracks and len(tracks[d.name].t) else mine[-1]["time"]
            for e, nxt in zip(mine, [*mine[1:], None]):
                state = str(e["detail"]).split(" (", 1)[0].strip()
                seg, parts = by_state[d.name].get(state, (None, ()))
                stop = nxt["time"] if nxt is not None else end_t
                if seg is None or stop <= e["time"]:
                    continue
                for cat, label, a, b in parts:  # a take-off's planned swap wait, capped to the state's flown span
                    lo, hi = e["time"] + a, stop if b is None else min(stop, e["time"] + b)
                    if hi > lo:
                        bars.append(Bar(d.name, cat, label, lo - t0, hi - t0))
        elif d.name in tracks:
            tr = tracks[d.name]
            armed = [float(tr.t[i]) for i in range(len(tr.t)) if tr.armed[i]]
            if armed:
                bars.append(Bar(d.name, "task", "flown (armed)", armed[0] - t0, armed[-1] - t0))
    return _merge(bars)


def write_timeline(plan, path, *, folder=None, telemetry: bool = False, dpi: int = 110) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    planned = planned_bars(plan)
    flown = flown_bars(plan, folder if folder is not None else plan.folder) if telemetry else []
    drones = [d.name for d in plan.drones]
    rows = []
    for name in drones:
        rows.append((name, "planned"))
        if telemetry:
            rows.append((name, "flown"))
    fig = Figure(figsize=(10, 1.5 + 0.55 * len(rows)))
    ax = fig.add_subplot(1, 1, 1)
    y_of = {r: len(rows) - 1 - k for k, r in enumerate(rows)}
    horizon = max([b.end for b in planned + flown] + [1.0])
    for kind, bars in (("planned", planned), ("flown", flown)):
        for b in bars:
            y = y_of[(b.drone, kind)]
            ax.barh(y, b.end - b.start, left=b.start, height=0.7 if kind == "planned" else 0.45,
                    color=CATEGORY_COLOURS[b.category], edgecolor="white", lw=0.5,
                    hatch="//" if kind == "flown" else None)
            if b.category in _LABELLED and (b.end - b.start) > horizon * 0.06:
                text = {"task": plot_text(b.label), "waiting": "wait", "ground": "ground"}[b.category]
                ax.text((b.start + b.end) / 2, y, text, ha="center", va="center", fontsize=7,
                        color=_LABELLED[b.category], clip_on=True)
    ms = plan.makespan
    ax.axvline(ms, color="#d62728", lw=1, ls="--")
    ax.text(ms, len(rows) - 0.4, f" makespan {ms:.0f} s", color="#d62728", fontsize=7, va="bottom")
    ax.set_yticks([y_of[r] for r in rows])
    ax.set_yticklabels([plot_text(r[0]) if r[1] == "planned" else f"{plot_text(r[0])} flown" for r in rows],
                       fontsize=8)
    ax.set_xlabel("time since take-off command (s)" + ("; flown: since the first flown state" if telemetry else ""))
    ax.set_xlim(0, horizon * 1.04)
    ax.set_ylim(-0.6, len(rows) - 0.1)
    ax.grid(axis="x", alpha=0.3)
    ax.set_title(f"{plot_text(plan.mission_name)}: timeline per drone (estimated{' and flown' if telemetry else ''})",
                 fontsize=10)
    handles = [Patch(color=c, label=k) for k, c in CATEGORY_COLOURS.items()]
    if telemetry:
        handles.append(Patch(facecolor="white", edgecolor="#333", hatch="//", label="flown"))
    # the legend in a strip of its own below the axes (a fixed 0.3 inch), so it never covers the axis label
    fig.legend(handles=handles, fontsize=7, ncol=len(handles), loc="lower center", frameon=False)
    fig.tight_layout(rect=(0.0, 0.3 / fig.get_figheight(), 1.0, 1.0))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata=png_metadata(plan))
    path = Path(path)
    atomic_write(path, buf.getvalue())
    return path
