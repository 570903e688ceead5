"""The table's cells: the trials of one network, depth-noise setting and scenario, kept as
``<out>/cells/<network>__<noise>__<scenario>.csv`` (one ``TrialResult`` row per trial)."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pegg.errors import DataError
from pegg.inference import GraspPredictor
from pegg.models.shipped import pretrained
from pegg.sim.config import SimConfig
from pegg.sim.graspers import GrasperFactory, grasper_factory, network_depth
from pegg.sim.options import ORACLE
from pegg.sim.trials import TrialResult, run_trial, write_trials

__all__ = [
    "NOISE",
    "ORACLE",
    "Cell",
    "cell_path",
    "finished_cell",
    "read_cell",
    "read_cells",
    "run_cell",
    "trained_noise",
]

NOISE = {"off": False, "on": True}
"""``--noise`` settings: the simulator's ``SimConfig.stereo``."""


def source_of(network: str) -> str | None:
    """How ``network`` is loaded: ``pretrained:<name>`` (its card gives its training data and
    hole rule), ``None`` for the oracle."""
    return None if network == ORACLE else f"pretrained:{network}"


def trained_noise(network: str) -> str:
    """The noise setting of the sensor ``network`` was trained on (``on``: stereo-like depth;
    the oracle's: ``off``)."""
    return "on" if network_depth("auto", source_of(network)) == "stereo" else "off"


@dataclass(frozen=True)
class Cell:
    """The trials of one network, noise setting and scenario: trials run, attempts made and
    objects lifted (static / dynamic: one attempt per trial)."""

    network: str
    noise: str
    scenario: str
    trials: int
    attempts: int
    lifted: int

    @property
    def rate(self) -> float:
        """Objects lifted / attempts (``nan`` without attempts)."""
        return self.lifted / self.attempts if self.attempts else math.nan


def cell_path(out: Path, network: str, noise: str, scenario: str) -> Path:
    return out / "cells" / f"{network}__{noise}__{scenario}.csv"


def read_cell(path: Path) -> Cell:
    """A cell file (``<network>__<noise>__<scenario>.csv``, one ``TrialResult`` row per trial)."""
    parts = path.stem.split("__")
    if len(parts) != 3:
        raise DataError(f"{path}: expected a cell file named <network>__<noise>__<scenario>.csv")
    network, noise, scenario = parts
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        attempts = sum(int(r["attempts"]) for r in rows)
        lifted = sum(int(r["cleared"]) for r in rows)
    except (KeyError, TypeError, ValueError) as error:  # UnicodeDecodeError is a ValueError
        raise DataError(
            f"{path}: not a cell file of python -m pegg.sim.table ({type(error).__name__}: "
            f"{error}); expected one trial per row with whole-number attempts and cleared"
        ) from None
    return Cell(network, noise, scenario, len(rows), attempts, lifted)


def finished_cell(out: Path, network: str, noise: str, scenario: str, trials: int) -> Cell | None:
    """The cell already in ``out`` with exactly ``trials`` trials (kept by a rerun), else
    ``None`` (not run, or run with another count: run again)."""
    path = cell_path(out, network, noise, scenario)
    if not path.is_file():
        return None
    cell = read_cell(path)
    return cell if cell.trials == trials else None


def read_cells(out: Path) -> list[Cell]:
    """Every cell file under ``out/cells`` as a :class:`Cell`."""
    return [read_cell(path) for path in sorted((out / "cells").glob("*__*__*.csv"))]


def cell_grasper(
    network: str, config: SimConfig, device: str = "cpu", pipeline: str = "metric"
) -> GrasperFactory:
    """The graspers of ``network`` on ``pipeline``: the oracle, or the shipped network of that
    name (loaded once, on ``device``, from its card: its training hole rule and scale)."""
    source = source_of(network)
    if source is None:
        return grasper_factory(config, pipeline=pipeline)
    pretrained(network)  # an unknown name is a one-line error before anything loads
    return grasper_factory(config, GraspPredictor(source, device=device), pipeline)


def run_cell(
    network: str,
    noise: str,
    scenario: str,
    trials: int,
    seed: int,
    out: Path,
    size: int = 160,
    objects: int = 5,
    device: str = "cpu",
    on_trial: Callable[[TrialResult], None] | None = None,
    pipeline: str = "metric",
) -> Cell:
    """Run one cell's trials (``0..trials-1`` of ``seed``; camera ``size`` px, clutter scenes
    of ``objects``, the grasper on ``pipeline``), write its CSV and read it back; ``on_trial``
    sees each trial's result. The file is written once the cell is complete, so an
    interrupted cell leaves none."""
    config = SimConfig(camera_size=size, clutter_objects=objects, stereo=NOISE[noise])
    make_grasper = cell_grasper(network, config, device, pipeline)
    results = []
    for trial in range(trials):
        result, _ = run_trial(scenario, trial, seed, config, make_grasper)
        results.append(result)
        if on_trial is not None:
            on_trial(result)
    return read_cell(write_trials(results, cell_path(out, network, noise, scenario)))
