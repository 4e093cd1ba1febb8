"""Write the README's figures of the L'Aquila survey: its static map (PNG) and its plan table (Markdown).

``python examples/laquila/make_figures.py [DOCS]`` transforms ``mission.xmi`` (beside this file) into a temporary
plan folder, checks it as ``flyaq transform`` does, and writes ``DOCS/images/laquila_map.png`` (what
``flyaq map PLAN --png`` draws) and ``DOCS/laquila_plan.md`` (the table ``flyaq transform`` prints, with its
caption lines: the task's makespan and what flyaq derived from the camera). DOCS defaults to the repository's
``docs/``. Each file is written atomically. Needs the terrain extra (rasterio) for ``dem.tif``.
"""

from __future__ import annotations

import html
import sys
import tempfile
from pathlib import Path

__all__ = ["markdown_cell", "markdown_table", "make_figures"]

HERE = Path(__file__).resolve().parent


def markdown_cell(text) -> str:
    """``text`` as the content of one Markdown table cell: HTML-escaped (no tag, no entity of its own), the
    column bar, backslash and Markdown's emphasis, code and link characters escaped, line breaks as spaces."""
    text = html.escape(" ".join(str(text).split()), quote=False)
    for ch in "\\|*_`[]#~":
        text = text.replace(ch, "\\" + ch)
    return text


def markdown_table(table) -> str:
    """A rich ``Table`` (the plan table) as a GitHub Markdown table, its caption lines below it."""
    heads = [markdown_cell(c.header) for c in table.columns]
    cells = [[markdown_cell(v) for v in c.cells] for c in table.columns]
    rows = [" | ".join(r) for r in zip(*cells)]
    align = ["---:" if c.justify == "right" else "---" for c in table.columns]
    lines = [f"| {' | '.join(heads)} |", f"| {' | '.join(align)} |", *(f"| {r} |" for r in rows)]
    caption = str(table.caption or "")
    return "\n".join(lines) + "\n" + "".join(f"\n{markdown_cell(c)}\n" for c in caption.splitlines() if c.strip())


def make_figures(docs: Path) -> tuple[Path, Path]:
    """Transform the example and write its map and plan table into ``docs``; the two paths written."""
    from flyaq.export import load_plan_data
    from flyaq.export.staticmap import write_png
    from flyaq.models.atomic import atomic_write_text
    from flyaq.plantable import plan_table
    from flyaq.transform import transform
    from flyaq.workspace import Workspace

    docs = Path(docs)
    (docs / "images").mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="flyaq-laquila-") as tmp:
        ws = Workspace()
        result = transform(ws, HERE / "mission.xmi", Path(tmp) / "plan", scripts=False)
        table, _ = plan_table(result)
        png = write_png(load_plan_data(Workspace(), Path(tmp) / "plan"), docs / "images" / "laquila_map.png")
    md = docs / "laquila_plan.md"
    atomic_write_text(md, markdown_table(table))
    return png, md


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parents[1] / "docs"
    for path in make_figures(target):
        print(f"wrote {path}")
