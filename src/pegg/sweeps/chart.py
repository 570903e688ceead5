"""The sweep's bar chart (``results.png``): ours beside the paper's, or one bar per run."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib import colormaps
from matplotlib.figure import Figure

from pegg.sweeps.collect import Record
from pegg.sweeps.table import Published, cell_value, grid, percent, sorted_by_value

__all__ = ["write_chart"]


def _mark_failed(ax: Any, x: float, label: str | None) -> None:
    ax.plot(
        [x],
        [2],
        marker="x",
        color="crimson",
        markersize=9,
        markeredgewidth=2,
        linestyle="none",
        label=label,
    )
    ax.text(x, 5, "failed", rotation=90, ha="center", va="bottom", fontsize=7, color="crimson")


def _plot_grid(
    ax: Any, records: Sequence[Record], rows: str, columns: str, paper: Published | None
) -> int:
    """Groups = rows; per column our bar (solid) and, when published, the paper's (hatched).

    Returns the number of groups.
    """
    row_labels, column_labels, cells = grid(records, rows, columns, paper)
    bars_per_column = 2 if paper is not None else 1
    width = 0.8 / (bars_per_column * len(column_labels))
    colors = [colormaps["tab10"](i) for i in range(10)]
    failed_label: str | None = "failed run"
    for j, column in enumerate(column_labels):
        color = colors[j % len(colors)]
        for i, row in enumerate(row_labels):
            x = i - 0.4 + width / 2 + j * bars_per_column * width
            runs = cells.get((row, column), [])
            value = cell_value(runs)
            ax.bar(
                x,
                0 if value is None else 100 * value,
                width,
                color=color,
                label=f"{columns}={column}" if i == 0 else None,
            )
            if value is not None:
                ax.text(x, 100 * value + 1, percent(value), ha="center", fontsize=7)
            elif runs:
                _mark_failed(ax, x, failed_label)
                failed_label = None
            if paper is not None:
                ax.bar(
                    x + width,
                    paper.get(row, {}).get(column, 0),
                    width,
                    fill=False,
                    edgecolor=color,
                    hatch="//",
                    label=f"{columns}={column} (paper)" if i == 0 else None,
                )
    ax.set_xticks(range(len(row_labels)), row_labels, rotation=15, ha="right")
    ax.set_xlabel(rows)
    return len(row_labels)


def _plot_list(ax: Any, records: Sequence[Record]) -> int:
    """One bar per run, best first (the order of the markdown list); returns the number of bars."""
    ordered = sorted_by_value(records)
    failed_label: str | None = "failed run"
    for x, r in enumerate(ordered):
        if r["value"] is not None and r["status"] == "ok":
            ax.bar(x, 100 * r["value"], 0.7, color="tab:blue")
            ax.text(x, 100 * r["value"] + 1, percent(r["value"]), ha="center", fontsize=7)
        else:
            _mark_failed(ax, x, failed_label)
            failed_label = None
    ax.set_xticks(
        range(len(ordered)), [f"job {r['job']}" for r in ordered], rotation=45, ha="right"
    )
    ax.set_xlabel("run")
    return len(ordered)


def write_chart(
    path: Path,
    records: Sequence[Record],
    rows: str | None,
    columns: str | None,
    paper: Published | None,
    title: str,
    metric: str,
) -> None:
    fig = Figure()
    ax = fig.subplots()
    if rows is not None and columns is not None:
        groups = _plot_grid(ax, records, rows, columns, paper)
    else:
        groups = _plot_list(ax, records)
    fig.set_size_inches(max(6.0, 1.2 * groups), 4.5)
    ax.set_ylim(0, 110)
    ax.set_ylabel(f"accuracy % ({metric})")
    ax.set_title(title or "Sweep results", fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.savefig(path, dpi=110, bbox_inches="tight")
