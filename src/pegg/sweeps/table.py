"""The sweep's markdown table (``results.md``): the paper's layout, or a list of runs.

Also the layout the chart shares: rows, columns and the records of every cell.
"""

from __future__ import annotations

import statistics
from collections.abc import Mapping, Sequence
from typing import Any

from omegaconf import DictConfig, OmegaConf

from pegg.sweeps.collect import Record
from pegg.training.results import RESULT_FILE

__all__ = ["DEFAULT_LABEL", "MEAN_STD_LABEL", "Published", "as_published", "results_table"]

#: The label of a job that did not override the row or column key.
DEFAULT_LABEL = "(default)"
#: The label of the last row of a table with ``mean_std`` (e.g. over cross-validation folds).
MEAN_STD_LABEL = "mean ± std"
#: The paper's figures: ``{row: {column: percent}}``.
Published = dict[str, dict[str, float]]


def as_published(published: Mapping[str, Any] | None) -> Published | None:
    """Plain ``{row: {column: percent}}`` with string keys (YAML may give ints or a DictConfig)."""
    if published is None:
        return None
    plain: Any = (
        OmegaConf.to_container(published, resolve=True)
        if isinstance(published, DictConfig)
        else published
    )
    if not isinstance(plain, Mapping):
        raise ValueError(f"published: expected a mapping row -> {{column: percent}}, got {plain!r}")
    table: Published = {}
    for row, cells in plain.items():
        if not isinstance(cells, Mapping):
            raise ValueError(
                f"published[{row!r}]: expected a mapping column -> percent, got {cells!r}"
            )
        table[str(row)] = {}
        for column, value in cells.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(
                    f"published[{row!r}][{column!r}]: expected a number, got {value!r}"
                )
            table[str(row)][str(column)] = float(value)
    return table


def percent(value: float) -> str:
    return f"{100 * value:.1f}"


def ordered(values: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(values))


def grid(
    records: Sequence[Record], rows: str, columns: str, published: Published | None
) -> tuple[list[str], list[str], dict[tuple[str, str], list[Record]]]:
    """Row labels (the paper's order first), column labels and the records of every cell."""

    def label(record: Record, key: str) -> str:
        return record["overrides"].get(key, DEFAULT_LABEL)

    paper = published or {}
    row_labels = ordered([*paper, *(label(r, rows) for r in records)])
    column_labels = ordered(
        [
            *(label(r, columns) for r in records),
            *(column for cells in paper.values() for column in cells),
        ]
    )
    cells: dict[tuple[str, str], list[Record]] = {}
    for record in records:
        cells.setdefault((label(record, rows), label(record, columns)), []).append(record)
    return row_labels, column_labels, cells


def cell_value(records: Sequence[Record]) -> float | None:
    """Mean score of the cell's successful runs (one run: its score); None when there is none."""
    values = [r["value"] for r in records if r["status"] == "ok" and r["value"] is not None]
    return sum(values) / len(values) if values else None


def _mean_std_text(values: Sequence[float], rows: int) -> str:
    """``mean ± sample std`` in % of a column's row scores; notes rows without a score."""
    if not values:
        return "n/a"
    std = statistics.stdev(values) if len(values) > 1 else 0.0
    text = f"{percent(statistics.fmean(values))} ± {percent(std)}"
    return text + (f" ({len(values)} of {rows} rows)" if len(values) < rows else "")


def _run_text(record: Record, metric: str) -> str:
    if record["status"] != "ok":
        return "failed"
    if record["value"] is None:
        return "n/a"
    return percent(record["value"]) + ("†" if record["metric"] != metric else "")


def _cell_text(records: Sequence[Record], metric: str, best: float | None) -> str:
    if not records:
        return "not run"
    runs = [_run_text(r, metric) for r in records]
    value = cell_value(records)
    if len(runs) == 1:
        text = runs[0]
    elif value is None:
        text = " / ".join(runs)
    else:
        text = f"{percent(value)} (mean of {', '.join(runs)})"
    return f"**{text}**" if value is not None and value == best else text


def _varying(records: Sequence[Record]) -> tuple[list[str], list[str]]:
    """Override keys whose value differs between jobs, and the ``key=value`` shared by all."""
    keys = ordered([key for r in records for key in r["overrides"]])
    varying, common = [], []
    for key in keys:
        values = {r["overrides"].get(key) for r in records}
        if len(values) > 1:
            varying.append(key)
        else:
            common.append(f"{key}={values.pop()}")
    return varying, common


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _markdown_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(_cell(c) for c in row) + " |" for row in body]


def _heading(
    records: Sequence[Record], title: str, metric: str, comparison: str, skip: Sequence[str]
) -> list[str]:
    """Title, what is compared, then notes: run counts, input size used, overrides, fallbacks."""
    ok = sum(r["status"] == "ok" for r in records)
    notes = [f"Runs: {len(records)} ({ok} ok, {len(records) - ok} failed)."]
    sizes = sorted({r["input_size"] for r in records if r["input_size"] is not None})
    if sizes:
        used = ", ".join(f"{s} px" for s in sizes)
        notes.append(f"Input size actually used (data.input_size): {used}.")
    varying, common = _varying(records)
    if common:
        notes.append("Common overrides: " + ", ".join(f"`{c}`" for c in common) + ".")
    if others := [f"`{key}`" for key in varying if key not in skip]:
        notes.append(
            "Other overrides that vary (a cell with several runs shows their mean): "
            f"{', '.join(others)}."
        )
    if fallbacks := [r for r in records if r["metric"] and r["metric"] != metric]:
        shown = ", ".join(f"job {r['job']} `{r['metric']}`" for r in fallbacks)
        notes.append(f"† no `{metric}` in the run's {RESULT_FILE}; shown instead: {shown}.")
    title = f"# {title or 'Sweep results'}"
    return [
        title,
        "",
        f"{comparison} Metric: `{metric}`, in %.",
        "",
        *(f"- {n}" for n in notes),
        "",
    ]


def _failures(records: Sequence[Record]) -> list[str]:
    failed = [r for r in records if r["status"] != "ok" or r["value"] is None]
    if not failed:
        return []
    lines = ["", "Runs without a score:"]
    for r in failed:
        overrides = " ".join(f"{k}={v}" for k, v in r["overrides"].items())
        error = r["error"].splitlines()[0] if r["error"] else r["status"]
        lines.append(f"- job {r['job']} ({overrides}): {_cell(error[:200])}")
    return lines


def sorted_by_value(records: Sequence[Record]) -> list[Record]:
    """Best score first; runs without a score last, in job order."""
    scored = sorted(
        (r for r in records if r["value"] is not None and r["status"] == "ok"),
        key=lambda r: -r["value"],
    )
    return scored + [r for r in records if r not in scored]


def results_table(
    records: Sequence[Record],
    rows: str | None = None,
    columns: str | None = None,
    published: Mapping[str, Any] | None = None,
    title: str = "",
    metric: str = "test/acc",
    mean_std: bool = False,
) -> str:
    """The sweep as markdown: a ``rows`` x ``columns`` grid like the paper's, or a list of runs.

    Grid cells show the score in % (a mean when several runs share a cell), ``failed`` or
    ``not run``, the best of each column in bold, and the paper's figure as ``(paper 91.0)``
    (``(paper —)`` where it has none) when ``published`` ({row: {column: percent}}) is given.
    ``mean_std`` adds a last row with each column's mean ± sample standard deviation over its
    rows' scores (the folds of a cross-validation).
    """
    if (rows is None) != (columns is None):
        raise ValueError(f"rows and columns go together, got rows={rows!r}, columns={columns!r}")
    paper = as_published(published)
    if rows is None or columns is None:
        return "\n".join(_list_table(records, title, metric)) + "\n"
    comparison = (
        "This run's numbers vs the paper's published figures (in parentheses)."
        if paper is not None
        else "This run's numbers."
    )
    comparison += " Best of each column in bold."
    if mean_std:
        comparison += (
            f" Last row: {MEAN_STD_LABEL} of each column over its rows (sample standard deviation)."
        )
    lines = _heading(records, title, metric, comparison, skip=(rows, columns))
    row_labels, column_labels, cells = grid(records, rows, columns, paper)
    best = {}
    for column in column_labels:
        values = [cell_value(cells.get((row, column), [])) for row in row_labels]
        best[column] = max((v for v in values if v is not None), default=None)
    body = []
    for row in row_labels:
        line = [row]
        for column in column_labels:
            text = _cell_text(cells.get((row, column), []), metric, best[column])
            if paper is not None:
                figure = paper.get(row, {}).get(column)
                text += f" (paper {figure:.1f})" if figure is not None else " (paper —)"
            line.append(text)
        body.append(line)
    if mean_std:
        scores = {
            c: [v for r in row_labels if (v := cell_value(cells.get((r, c), []))) is not None]
            for c in column_labels
        }
        body.append(
            [MEAN_STD_LABEL, *(_mean_std_text(scores[c], len(row_labels)) for c in column_labels)]
        )
    lines += _markdown_table([rows, *(f"{columns}={c}" for c in column_labels)], body)
    return "\n".join(lines + _failures(records)) + "\n"


def _list_table(records: Sequence[Record], title: str, metric: str) -> list[str]:
    varying, _ = _varying(records)
    lines = _heading(records, title, metric, "This run's numbers, best first.", skip=varying)
    body = [
        [
            r["job"],
            *(r["overrides"].get(k, DEFAULT_LABEL) for k in varying),
            r["status"],
            _run_text(r, metric),
        ]
        for r in sorted_by_value(records)
    ]
    lines += _markdown_table(["job", *varying, "status", f"{metric} %"], body)
    return lines + _failures(records)
