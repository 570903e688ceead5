"""Sweep results: one table and one chart per Hydra multirun, beside the paper's figures.

Every job of a sweep is a sub-folder of the sweep directory holding ``.hydra/overrides.yaml``
(written by Hydra when the job starts) and, unless the job crashed, ``result.json`` (written by
``pegg.training.run.write_result``). :class:`SweepResults`, a Hydra callback, collects them at the
end of a multirun into ``results.csv``, ``results.md`` and ``results.png`` in the sweep directory;
the table is laid out like the paper's (``rows`` x ``columns`` override keys) when those are given,
and is a list of runs sorted by score otherwise. For an existing (e.g. interrupted) sweep::

    python -m pegg.sweeps logs/sweeps/ablation/2024-05-01_12-00-00

rebuilds the three files, with the settings of the sweep's ``multirun.yaml`` unless told others.
Scores in ``result.json`` are fractions in [0, 1]; the table and the chart show percent.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from hydra.experimental.callback import Callback
from matplotlib import colormaps
from matplotlib.figure import Figure
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

#: Written by ``pegg.training.run`` (not imported from there: that module pulls in torch).
RESULT_FILE = "result.json"
OVERRIDES_FILE = Path(".hydra") / "overrides.yaml"
#: Where a job's resolved ``data.input_size`` is looked up: the run's own resolved copy, Hydra's.
CONFIG_FILES = ("config.yaml", str(Path(".hydra") / "config.yaml"))
FALLBACK_METRICS = ("test/acc", "val/acc_best", "val/acc")
OUTPUT_FILES = {"csv": "results.csv", "md": "results.md", "png": "results.png"}
NO_RESULT = f"no {RESULT_FILE} (crashed?)"
#: How sweep configs name the callback (``__name__`` is ``__main__`` under ``python -m``).
CALLBACK_TARGET = "pegg.sweeps.SweepResults"
DEFAULT_LABEL = "(default)"

Record = dict[str, Any]
Published = dict[str, dict[str, float]]


# --- collecting ------------------------------------------------------------------------------


def parse_overrides(overrides: Sequence[str]) -> dict[str, str]:
    """``["+a.b=1", "modality=d", "input_size='480'"]`` -> ``{"a.b": "1", "modality": "d",
    "input_size": "480"}``: values stay strings, without the quotes Hydra's grammar needs for
    numeric group choices."""
    parsed = {}
    for override in overrides:
        key, _, value = str(override).partition("=")
        if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
            value = value[1:-1]
        parsed[key.lstrip("+")] = value
    return parsed


def _job_sort_key(path: Path) -> tuple[int, int | str]:
    return (0, int(path.name)) if path.name.isdigit() else (1, path.name)


def _read_overrides(job_dir: Path, result: Mapping[str, Any] | None) -> dict[str, str]:
    path = job_dir / OVERRIDES_FILE
    overrides = (
        yaml.safe_load(path.read_text()) if path.exists() else (result or {}).get("overrides")
    )
    if overrides is None:
        overrides = []
    if not isinstance(overrides, list):
        raise ValueError(
            f"{path}: expected a YAML list of overrides such as 'modality=d', "
            f"got {type(overrides).__name__}"
        )
    return parse_overrides(overrides)


def _read_input_size(job_dir: Path) -> int | None:
    """``data.input_size`` the job really used (a budget may override the swept value)."""
    for name in CONFIG_FILES:
        path = job_dir / name
        if not path.exists():
            continue
        try:
            config = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError:
            continue
        data = config.get("data") if isinstance(config, dict) else None
        size = data.get("input_size") if isinstance(data, dict) else None
        if isinstance(size, int) and not isinstance(size, bool):
            return size
    return None


def _pick_metric(metrics: Mapping[str, Any], names: Sequence[str], path: Path) -> tuple[str, float]:
    """The first of ``names`` with a finite value in ``metrics``; ``("", nan)`` when none has."""
    for name in names:
        value = metrics.get(name)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{path}: field metrics[{name!r}] should be a number, got {value!r}")
        if math.isfinite(value):
            return name, float(value)
    return "", math.nan


def _read_job(job_dir: Path, names: Sequence[str]) -> Record:
    record: Record = {
        "job": job_dir.name,
        "status": "failed",
        "metric": "",
        "value": None,
        "error": NO_RESULT,
        "input_size": _read_input_size(job_dir),
    }
    path = job_dir / RESULT_FILE
    result = None
    if path.exists():
        try:
            result = json.loads(path.read_text())
        except json.JSONDecodeError as error:
            record["error"] = f"unreadable {RESULT_FILE}: {error}"
    record["overrides"] = _read_overrides(job_dir, result)
    if result is None:
        return record
    status = result.get("status") if isinstance(result, dict) else None
    if status not in ("ok", "failed"):
        raise ValueError(f"{path}: field 'status' should be 'ok' or 'failed', got {status!r}")
    record["status"] = status
    record["error"] = str(result.get("error") or "")
    if status == "ok":
        metrics = result.get("metrics") or {}
        if not isinstance(metrics, dict):
            raise ValueError(f"{path}: field 'metrics' should be a mapping of names to numbers")
        record["metric"], value = _pick_metric(metrics, names, path)
        record["value"] = value if record["metric"] else None
        if not record["metric"]:
            record["error"] = f"none of {', '.join(names)} in {RESULT_FILE}"
    return record


def collect_results(
    sweep_dir: str | Path,
    metric: str = "test/acc",
    fallback_metrics: Sequence[str] = FALLBACK_METRICS,
) -> list[Record]:
    """One record per job folder of ``sweep_dir``, in job order.

    A record holds ``job`` (folder name), ``overrides`` (key -> value strings), ``status`` ("ok" or
    "failed"), ``metric`` (the name used: ``metric``, else the first of ``fallback_metrics``
    present; "" when none), ``value`` (a fraction in [0, 1], or None), ``error`` ("" when none) and
    ``input_size`` (the ``data.input_size`` the job used, from its config; None when unknown).
    """
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"sweep directory {sweep_dir} does not exist")
    names = [metric, *(name for name in fallback_metrics if name != metric)]
    jobs = [
        path
        for path in sweep_dir.iterdir()
        if (path / OVERRIDES_FILE).exists() or (path / RESULT_FILE).exists()
    ]
    return [_read_job(path, names) for path in sorted(jobs, key=_job_sort_key)]


# --- the table -------------------------------------------------------------------------------


def _as_published(published: Mapping[str, Any] | None) -> Published | None:
    """Plain ``{row: {column: percent}}`` with string keys (YAML may give ints or a DictConfig)."""
    if published is None:
        return None
    if isinstance(published, DictConfig):
        published = OmegaConf.to_container(published, resolve=True)
    if not isinstance(published, Mapping):
        raise ValueError(
            f"published: expected a mapping row -> {{column: percent}}, got {published!r}"
        )
    table: Published = {}
    for row, cells in published.items():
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


def _percent(value: float) -> str:
    return f"{100 * value:.1f}"


def _ordered(values: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(values))


def _grid(
    records: Sequence[Record], rows: str, columns: str, published: Published | None
) -> tuple[list[str], list[str], dict[tuple[str, str], list[Record]]]:
    """Row labels (the paper's order first), column labels and the records of every cell."""

    def label(record: Record, key: str) -> str:
        return record["overrides"].get(key, DEFAULT_LABEL)

    paper = published or {}
    row_labels = _ordered([*paper, *(label(r, rows) for r in records)])
    column_labels = _ordered(
        [
            *(label(r, columns) for r in records),
            *(column for cells in paper.values() for column in cells),
        ]
    )
    cells: dict[tuple[str, str], list[Record]] = {}
    for record in records:
        cells.setdefault((label(record, rows), label(record, columns)), []).append(record)
    return row_labels, column_labels, cells


def _cell_value(records: Sequence[Record]) -> float | None:
    """Mean score of the cell's successful runs (one run: its score); None when there is none."""
    values = [r["value"] for r in records if r["status"] == "ok" and r["value"] is not None]
    return sum(values) / len(values) if values else None


def _run_text(record: Record, metric: str) -> str:
    if record["status"] != "ok":
        return "failed"
    if record["value"] is None:
        return "n/a"
    return _percent(record["value"]) + ("†" if record["metric"] != metric else "")


def _cell_text(records: Sequence[Record], metric: str, best: float | None) -> str:
    if not records:
        return "not run"
    runs = [_run_text(r, metric) for r in records]
    value = _cell_value(records)
    if len(runs) == 1:
        text = runs[0]
    elif value is None:
        text = " / ".join(runs)
    else:
        text = f"{_percent(value)} (mean of {', '.join(runs)})"
    return f"**{text}**" if value is not None and value == best else text


def _varying(records: Sequence[Record]) -> tuple[list[str], list[str]]:
    """Override keys whose value differs between jobs, and the ``key=value`` shared by all."""
    keys = _ordered([key for r in records for key in r["overrides"]])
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


def _sorted_by_value(records: Sequence[Record]) -> list[Record]:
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
) -> str:
    """The sweep as markdown: a ``rows`` x ``columns`` grid like the paper's, or a list of runs.

    Grid cells show the score in % (a mean when several runs share a cell), ``failed`` or
    ``not run``, the best of each column in bold, and the paper's figure as ``(paper 91.0)``
    (``(paper —)`` where it has none) when ``published`` ({row: {column: percent}}) is given.
    """
    if (rows is None) != (columns is None):
        raise ValueError(f"rows and columns go together, got rows={rows!r}, columns={columns!r}")
    paper = _as_published(published)
    if rows is None or columns is None:
        return "\n".join(_list_table(records, title, metric)) + "\n"
    comparison = (
        "This run's numbers vs the paper's published figures (in parentheses)."
        if paper is not None
        else "This run's numbers."
    )
    lines = _heading(
        records, title, metric, comparison + " Best of each column in bold.", skip=(rows, columns)
    )
    row_labels, column_labels, cells = _grid(records, rows, columns, paper)
    best = {}
    for column in column_labels:
        values = [_cell_value(cells.get((row, column), [])) for row in row_labels]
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
        for r in _sorted_by_value(records)
    ]
    lines += _markdown_table(["job", *varying, "status", f"{metric} %"], body)
    return lines + _failures(records)


# --- the files -------------------------------------------------------------------------------


def _write_csv(path: Path, records: Sequence[Record]) -> None:
    keys = _ordered([key for r in records for key in r["overrides"]])
    fields = ["job", *keys, "input_size_used", "status", "metric", "value", "error"]
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=fields)
        writer.writeheader()
        for r in records:
            writer.writerow(
                {
                    "job": r["job"],
                    **r["overrides"],
                    "status": r["status"],
                    "input_size_used": "" if r["input_size"] is None else r["input_size"],
                    "metric": r["metric"],
                    "value": "" if r["value"] is None else repr(r["value"]),
                    "error": r["error"],
                }
            )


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
    row_labels, column_labels, cells = _grid(records, rows, columns, paper)
    bars_per_column = 2 if paper is not None else 1
    width = 0.8 / (bars_per_column * len(column_labels))
    colors = colormaps["tab10"].colors
    failed_label: str | None = "failed run"
    for j, column in enumerate(column_labels):
        color = colors[j % len(colors)]
        for i, row in enumerate(row_labels):
            x = i - 0.4 + width / 2 + j * bars_per_column * width
            runs = cells.get((row, column), [])
            value = _cell_value(runs)
            ax.bar(
                x,
                0 if value is None else 100 * value,
                width,
                color=color,
                label=f"{columns}={column}" if i == 0 else None,
            )
            if value is not None:
                ax.text(x, 100 * value + 1, _percent(value), ha="center", fontsize=7)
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
    ordered = _sorted_by_value(records)
    failed_label: str | None = "failed run"
    for x, r in enumerate(ordered):
        if r["value"] is not None and r["status"] == "ok":
            ax.bar(x, 100 * r["value"], 0.7, color="tab:blue")
            ax.text(x, 100 * r["value"] + 1, _percent(r["value"]), ha="center", fontsize=7)
        else:
            _mark_failed(ax, x, failed_label)
            failed_label = None
    ax.set_xticks(
        range(len(ordered)), [f"job {r['job']}" for r in ordered], rotation=45, ha="right"
    )
    ax.set_xlabel("run")
    return len(ordered)


def _write_chart(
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


def write_results(
    sweep_dir: str | Path,
    records: Sequence[Record],
    rows: str | None = None,
    columns: str | None = None,
    published: Mapping[str, Any] | None = None,
    title: str = "",
    metric: str = "test/acc",
) -> dict[str, Path]:
    """Write ``results.csv``, ``results.md`` and ``results.png`` into ``sweep_dir``.

    The CSV has one row per job: ``job``, every override key, ``input_size_used``, ``status``,
    ``metric`` (the name used), ``value`` (a fraction in [0, 1]) and ``error``.
    Returns the paths written, keyed ``csv``, ``md`` and ``png``.
    """
    markdown = results_table(records, rows, columns, published, title, metric)
    paths = {kind: Path(sweep_dir) / name for kind, name in OUTPUT_FILES.items()}
    _write_csv(paths["csv"], records)
    paths["md"].write_text(markdown)
    _write_chart(paths["png"], records, rows, columns, _as_published(published), title, metric)
    return paths


# --- the callback and the command line -------------------------------------------------------


class SweepResults(Callback):
    """Hydra callback: at the end of a multirun, write the sweep's table and chart (see module).

    Configured under ``hydra.callbacks`` (see ``sweeps/*.yaml``): ``rows``/``columns`` are override
    keys (e.g. ``ablation``/``modality``), ``metric`` the score read from each ``result.json``
    (else the first of ``fallback_metrics`` present), ``published`` the paper's figures in %.
    """

    def __init__(
        self,
        title: str = "",
        rows: str | None = None,
        columns: str | None = None,
        metric: str = "test/acc",
        published: Mapping[str, Any] | None = None,
        fallback_metrics: Sequence[str] = FALLBACK_METRICS,
    ) -> None:
        if (rows is None) != (columns is None):
            raise ValueError(
                f"SweepResults: rows and columns go together, got rows={rows!r}, "
                f"columns={columns!r}"
            )
        self.title = title
        self.rows = rows
        self.columns = columns
        self.metric = metric
        self.published = _as_published(published)
        self.fallback_metrics = tuple(fallback_metrics)

    def report(self, sweep_dir: str | Path) -> dict[str, Path]:
        """Collect ``sweep_dir``, write the three files, print and log the table and the paths."""
        records = collect_results(sweep_dir, self.metric, self.fallback_metrics)
        if not records:
            raise ValueError(
                f"no job folders (with {OVERRIDES_FILE} or {RESULT_FILE}) in {sweep_dir}"
            )
        paths = write_results(
            sweep_dir, records, self.rows, self.columns, self.published, self.title, self.metric
        )
        written = "\n".join(f"  {path}" for path in paths.values())
        message = f"{paths['md'].read_text()}\nSweep results written:\n{written}"
        log.info(message)
        print(message)
        return paths

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        try:
            self.report(sweep_dir)
        except Exception:  # the runs are done and kept: never fail the sweep over its summary
            log.exception(
                "could not write the sweep results; rebuild them with `python -m pegg.sweeps %s`",
                sweep_dir,
            )


def _saved_settings(sweep_dir: Path) -> dict[str, Any]:
    """The SweepResults arguments in the sweep's ``multirun.yaml`` (empty when there are none)."""
    path = sweep_dir / "multirun.yaml"
    if not path.exists():
        return {}
    config = yaml.safe_load(path.read_text()) or {}
    callbacks = (config.get("hydra") or {}).get("callbacks") or {}
    for settings in callbacks.values():
        if isinstance(settings, dict) and settings.get("_target_") == CALLBACK_TARGET:
            return {k: v for k, v in settings.items() if k != "_target_"}
    return {}


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m pegg.sweeps",
        description="Rebuild results.csv/.md/.png of an existing sweep directory. Settings not "
        "given come from the sweep's multirun.yaml (its SweepResults callback).",
    )
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--rows", help="override key whose values are the table's rows")
    parser.add_argument("--columns", help="override key whose values are the table's columns")
    parser.add_argument("--metric", help="metric of result.json to show (default test/acc)")
    parser.add_argument("--title")
    args = parser.parse_args(argv)
    settings = _saved_settings(args.sweep_dir)
    if any(getattr(args, k) not in (None, settings.get(k)) for k in ("rows", "columns")):
        settings.pop("published", None)  # the saved figures belong to the saved layout
    settings.update(
        {
            k: v
            for k in ("rows", "columns", "metric", "title")
            if (v := getattr(args, k)) is not None
        }
    )
    try:
        SweepResults(**settings).report(args.sweep_dir)
    except (FileNotFoundError, ValueError) as error:
        parser.exit(2, f"pegg.sweeps: {error}\n")


if __name__ == "__main__":
    main()
