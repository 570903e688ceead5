"""The Hydra callback that ends every sweep with its table and chart (``hydra.callbacks``)."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from pegg import atomic
from pegg.sweeps.chart import write_chart
from pegg.sweeps.collect import (
    FALLBACK_METRICS,
    OVERRIDES_FILE,
    Record,
    collect_results,
    write_csv,
)
from pegg.sweeps.table import as_published, results_table
from pegg.training.results import RESULT_FILE

__all__ = ["OUTPUT_FILES", "SweepResults", "write_results"]

log = logging.getLogger(__name__)

OUTPUT_FILES = {"csv": "results.csv", "md": "results.md", "png": "results.png"}


def write_results(
    sweep_dir: str | Path,
    records: Sequence[Record],
    rows: str | None = None,
    columns: str | None = None,
    published: Mapping[str, Any] | None = None,
    title: str = "",
    metric: str = "test/acc",
    mean_std: bool = False,
) -> dict[str, Path]:
    """Write ``results.csv``, ``results.md`` and ``results.png`` into ``sweep_dir``
    (``mean_std``: the table's last row is each column's mean ± std, see ``results_table``).

    The CSV has one row per job: ``job``, every override key, ``input_size_used``, ``status``,
    ``metric`` (the name used), ``value`` (a fraction in [0, 1]) and ``error``.
    Returns the paths written, keyed ``csv``, ``md`` and ``png``.
    """
    markdown = results_table(records, rows, columns, published, title, metric, mean_std)
    paths = {kind: Path(sweep_dir) / name for kind, name in OUTPUT_FILES.items()}
    write_csv(paths["csv"], records)
    atomic.write_text(paths["md"], markdown)
    write_chart(paths["png"], records, rows, columns, as_published(published), title, metric)
    return paths


class SweepResults(Callback):
    """Hydra callback: at the end of a multirun, write the sweep's table and chart (see module).

    Configured under ``hydra.callbacks`` (see ``conf/sweep/*.yaml``): ``rows``/``columns`` are
    override keys (e.g. ``ablation``/``modality``), ``metric`` the score read from each
    ``result.json`` (else the first of ``fallback_metrics`` present), ``published`` the paper's
    figures in %, ``mean_std`` a last row of mean ± std over the rows (cross-validation folds).
    """

    def __init__(
        self,
        title: str = "",
        rows: str | None = None,
        columns: str | None = None,
        metric: str = "test/acc",
        published: Mapping[str, Any] | None = None,
        fallback_metrics: Sequence[str] = FALLBACK_METRICS,
        mean_std: bool = False,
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
        self.published = as_published(published)
        self.fallback_metrics = tuple(fallback_metrics)
        self.mean_std = bool(mean_std)

    def report(self, sweep_dir: str | Path) -> dict[str, Path]:
        """Collect ``sweep_dir``, write the three files, print and log the table and the paths."""
        records = collect_results(sweep_dir, self.metric, self.fallback_metrics)
        if not records:
            raise ValueError(
                f"no job folders (with {OVERRIDES_FILE} or {RESULT_FILE}) in {sweep_dir}"
            )
        paths = write_results(
            sweep_dir,
            records,
            self.rows,
            self.columns,
            self.published,
            self.title,
            self.metric,
            self.mean_std,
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
