"""Collecting a sweep: one record per job folder, from Hydra's files and the job's result.json.

Every job of a sweep is a sub-folder of the sweep directory holding ``.hydra/overrides.yaml``
(written by Hydra when the job starts) and, unless the job crashed, ``result.json`` (written by
training, :mod:`pegg.training.results`). Scores are fractions in [0, 1].
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from pegg import atomic
from pegg.training.results import RESULT_FILE, read_result

__all__ = [
    "FALLBACK_METRICS",
    "NO_RESULT",
    "OVERRIDES_FILE",
    "Record",
    "collect_results",
    "parse_overrides",
    "write_csv",
]

OVERRIDES_FILE = Path(".hydra") / "overrides.yaml"
#: Where a job's resolved ``data.input_size`` is looked up: the run's own resolved copy, Hydra's.
CONFIG_FILES = ("config.yaml", str(Path(".hydra") / "config.yaml"))
FALLBACK_METRICS = ("test/acc", "val/acc_best", "val/acc")
NO_RESULT = f"no {RESULT_FILE} (crashed?)"

#: One job: ``job``, ``overrides``, ``status``, ``metric``, ``value``, ``error``, ``input_size``.
Record = dict[str, Any]


def parse_overrides(overrides: Sequence[str]) -> dict[str, str]:
    """``["+a.b=1", "modality=d", "data.input_size=480"]`` -> ``{"a.b": "1", "modality": "d",
    "data.input_size": "480"}``: keys without ``+`` prefixes, values as written."""
    parsed = {}
    for override in overrides:
        key, _, value = str(override).partition("=")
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
    try:
        result = read_result(job_dir)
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


def write_csv(path: Path, records: Sequence[Record]) -> None:
    """``results.csv``: one row per job: ``job``, every override key, ``input_size_used``,
    ``status``, ``metric`` (the name used), ``value`` (a fraction in [0, 1]) and ``error``."""
    keys = list(dict.fromkeys([key for r in records for key in r["overrides"]]))
    fields = ["job", *keys, "input_size_used", "status", "metric", "value", "error"]
    with atomic.replacing(path, newline="") as file:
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
