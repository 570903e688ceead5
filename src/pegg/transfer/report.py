"""The benchmark's files: ``results.csv`` (one row per set, network, path and frame),
``summary.csv`` (one per set, network and path), ``results.md`` (the table) and
``results.png`` (its heat maps). Each is written to a temporary sibling and renamed into place,
so a reader never sees half a file."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from pegg import atomic
from pegg.transfer.benchmark import FrameRecord, Summary
from pegg.transfer.scoring import ORACLE
from pegg.transfer.sets import SETS

__all__ = ["SCORES", "summary_table", "write_chart", "write_report"]

SCORES = (
    ("top1_plausible", "top-1 plausible"),
    ("top5_plausible_share", "top-5 plausible share"),
    ("rectangle", "rectangle metric"),
)
"""The scores of a :class:`Summary`, as the table and chart name them."""
HELD_OUT = "held-out mean"


def _csv(rows: Sequence[object], path: Path) -> Path:
    buffer = io.StringIO(newline="")
    names = [f.name for f in fields(rows[0])] if rows else []  # type: ignore[arg-type]
    writer = csv.DictWriter(buffer, fieldnames=names)
    writer.writeheader()
    writer.writerows(asdict(r) for r in rows)  # type: ignore[call-overload]
    return atomic.write_bytes(path, buffer.getvalue().encode())


def _percent(value: float) -> str:
    return "—" if math.isnan(value) else f"{100 * value:.1f}"


def _rows(summaries: Sequence[Summary]) -> list[tuple[str, str]]:
    """(network, path) rows in order of appearance, the oracle last."""
    rows = list(dict.fromkeys((s.network, s.path) for s in summaries))
    return [r for r in rows if r[0] != ORACLE] + [r for r in rows if r[0] == ORACLE]


def _sets(summaries: Sequence[Summary]) -> list[str]:
    present = {s.set for s in summaries}
    return [name for name in SETS if name in present]


def _held_out_mean(cells: Sequence[Summary | None], score: str) -> float:
    values = [getattr(c, score) for c in cells if c is not None and c.set != "realistic"]
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan


def summary_table(summaries: Sequence[Summary]) -> str:
    """The markdown table: a row per network and path (the oracle last), a column per set and
    the mean over the held-out (``transfer_*``) sets; each cell ``top-1 plausible / top-5
    plausible share / rectangle metric``, in %."""
    index = {(s.set, s.network, s.path): s for s in summaries}
    sets = _sets(summaries)
    frames = {name: max(s.frames for s in summaries if s.set == name) for name in sets}
    heads = [f"{name} ({frames[name]})" for name in sets]
    lines = [
        "| network | path | " + " | ".join(heads) + f" | {HELD_OUT} |",
        "|---|---|" + "---|" * (len(sets) + 1),
    ]
    for network, path in _rows(summaries):
        cells = [index.get((name, network, path)) for name in sets]
        text = [
            "not run" if c is None else " / ".join(_percent(getattr(c, k)) for k, _ in SCORES)
            for c in cells
        ]
        mean = " / ".join(_percent(_held_out_mean(cells, k)) for k, _ in SCORES)
        lines.append(f"| {network} | {path} | " + " | ".join(text) + f" | {mean} |")
    return "\n".join(lines) + "\n"


def write_chart(summaries: Sequence[Summary], path: Path) -> Path:
    """Heat maps, one panel per score: a row per network and path (the oracle last), a column
    per set and the held-out mean, each cell coloured by its % and labelled with it (grey:
    not run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    index = {(s.set, s.network, s.path): s for s in summaries}
    sets, rows = _sets(summaries), _rows(summaries)
    columns = [*sets, HELD_OUT]
    fig, axes = plt.subplots(
        1,
        len(SCORES),
        figsize=(4.2 * len(SCORES) + 2.5, 0.32 * len(rows) + 1.8),
        sharey=True,
        squeeze=False,
    )
    for ax, (score, title) in zip(axes[0], SCORES, strict=True):
        grid = np.full((len(rows), len(columns)), np.nan)
        for i, (network, route) in enumerate(rows):
            cells = [index.get((name, network, route)) for name in sets]
            for j, cell in enumerate(cells):
                if cell is not None:
                    grid[i, j] = 100 * getattr(cell, score)
            grid[i, -1] = 100 * _held_out_mean(cells, score)
        shown = np.ma.masked_invalid(grid)
        cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
        ax.imshow(shown, cmap=cmap, vmin=0, vmax=100, aspect="auto")
        for (i, j), value in np.ndenumerate(grid):
            if not math.isnan(value):
                colour = "black" if value > 60 else "white"
                ax.text(j, i, f"{value:.0f}", ha="center", va="center", fontsize=7, color=colour)
        ax.axvline(len(sets) - 0.5, color="white", linewidth=2)
        ax.set_xticks(range(len(columns)), [c.replace("transfer_", "") for c in columns])
        ax.tick_params(axis="x", labelrotation=45, labelsize=8)
        ax.set_title(f"{title} %", fontsize=10)
    axes[0][0].set_yticks(range(len(rows)), [f"{n} ({r})" for n, r in rows], fontsize=8)
    fig.suptitle("transfer benchmark: held-out synthetic sets (last column: mean of transfer_*)")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    return atomic.write_bytes(path, buffer.getvalue())


def write_report(
    out: Path, records: Sequence[FrameRecord], summaries: Sequence[Summary], settings: str
) -> dict[str, Path]:
    """``results.csv``, ``summary.csv``, ``results.md`` (``settings``, then the table) and
    ``results.png`` in ``out``; returns their paths by name."""
    out = Path(out)
    legend = (
        "Each cell: top-1 plausible % / top-5 plausible share % / rectangle metric % "
        "(frames per set in the header).\n"
    )
    markdown = f"# Transfer benchmark\n\n{settings}\n\n{legend}\n{summary_table(summaries)}"
    return {
        "results_csv": _csv(records, out / "results.csv"),
        "summary_csv": _csv(summaries, out / "summary.csv"),
        "results_md": atomic.write_bytes(out / "results.md", markdown.encode()),
        "results_png": write_chart(summaries, out / "results.png"),
    }
