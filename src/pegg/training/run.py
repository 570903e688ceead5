"""The work behind ``train.py`` and ``eval.py``: compose objects from a config and run them."""

from __future__ import annotations

import csv
import logging
import shlex
import shutil
import traceback
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path
from typing import Any, cast

import lightning as L
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import CSVLogger
from omegaconf import DictConfig, OmegaConf, open_dict

from pegg import atomic
from pegg.card import Provenance, config_hash
from pegg.cpu import AUTO, cpu_line, resolve_trainer_precision
from pegg.errors import TrainingDiverged, user_error_in
from pegg.training import results
from pegg.training.checkpoint import AtomicCheckpointIO, check_resumable, init_weights
from pegg.training.checks import validate_train_config
from pegg.training.results import (
    RESULT_FILE,
    RunFolderInUse,
    check_run_folder,
    first_process,
    output_dir,
)
from pegg.training.run_lock import claimed_run_folder, created_by_this_process

log = logging.getLogger(__name__)


def instantiate_group(group: DictConfig | None) -> list[Any]:
    """Instantiate every entry of a config group that is a mapping of named objects."""
    if not group:
        return []
    return [instantiate(node) for node in group.values() if node and "_target_" in node]


def _is_multirun() -> bool:
    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def _overrides() -> list[str]:
    return list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []


def _record(cfg: DictConfig, payload: dict[str, Any]) -> Path | None:
    """Write ``result.json`` (status, metrics, overrides) into the run's output folder (by the
    first process only, under DDP)."""
    if not first_process():
        return None
    return results.write_result(output_dir(cfg), {"overrides": _overrides(), **payload})


def _finish_wandb() -> None:
    try:
        import wandb
    except ImportError:  # pragma: no cover
        return
    if wandb.run is not None:
        wandb.finish()


def fit(cfg: DictConfig) -> dict[str, Any]:
    """Train (and test) one configuration; returns the final metrics.

    A Weights & Biases run it started is finished on the way out (also after an error), so the
    next ``fit`` in the same process (a multirun, a test) starts a run of its own.
    """
    try:
        with _claimed_output_dir(cfg):
            return _fit(cfg)
    finally:
        _finish_wandb()


def _claimed_output_dir(cfg: DictConfig) -> AbstractContextManager[Any]:
    """The run lock on the output folder (:mod:`pegg.training.run_lock`; the first process
    only), refusing a folder that holds another run's records (resuming in place aside)."""
    if not first_process():
        return nullcontext()
    out = output_dir(cfg)
    return claimed_run_folder(
        out,
        lambda: check_run_folder(out, cfg.get("ckpt_path"), "paths.output_dir", ignore=(".hydra",)),
        "paths.output_dir",
    )


def _keep_csv_history(loggers: list[Any]) -> None:
    """Resuming in place: Lightning's CSV logger deletes the ``metrics.csv`` it finds; its rows
    are given back to the logger, which writes them before the resumed run's rows."""
    for logger in loggers:
        path = Path(logger.log_dir) / "metrics.csv" if isinstance(logger, CSVLogger) else None
        if path is not None and path.is_file():
            with open(path, newline="") as f:
                rows = list(csv.DictReader(f))
            logger.experiment.metrics[:0] = rows  # .experiment deletes the file


def _checkpoints(trainer: L.Trainer) -> tuple[ModelCheckpoint | None, ModelCheckpoint | None]:
    """The run's ``(best, last)`` checkpoint callbacks: the one with a monitored metric
    (``best.ckpt``) and the one without (``last.ckpt``, every epoch); ``None`` where absent."""
    found = [c for c in trainer.callbacks if isinstance(c, ModelCheckpoint)]  # type: ignore[attr-defined]
    best = next((c for c in found if c.monitor is not None), None)
    last = next((c for c in found if c.monitor is None), None)
    return best, last


def _checkpoint_paths(trainer: L.Trainer) -> dict[str, str | None]:
    """``best_checkpoint`` and ``last_checkpoint``: the files written (``None`` when none was)."""
    best, last = _checkpoints(trainer)

    def written(callback: ModelCheckpoint | None, attribute: str) -> str | None:
        path = getattr(callback, attribute, "") if callback is not None else ""
        return path if path and Path(path).is_file() else None

    return {
        "best_checkpoint": written(best, "best_model_path"),
        "last_checkpoint": written(last, "best_model_path"),
    }


def resolve_precision(cfg: DictConfig) -> None:
    """Replace ``trainer.precision=auto`` by what this machine computes fastest
    (:func:`pegg.cpu.resolve_trainer_precision`: bf16-mixed only on native bf16) before the
    Trainer is built, and log one line naming the CPU, its instruction sets and the precision
    that runs."""
    given = cfg.trainer.get("precision", AUTO)
    precision = resolve_trainer_precision(given, str(cfg.trainer.get("accelerator", "cpu")))
    with open_dict(cfg):
        cfg.trainer.precision = precision
    chosen = f"{precision} (auto)" if given == AUTO else str(precision)
    log.info("%s", cpu_line(precision=chosen))


def _fit(cfg: DictConfig) -> dict[str, Any]:
    out = output_dir(cfg)
    validate_train_config(cfg)
    resolve_precision(cfg)
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    if first_process():
        out.mkdir(parents=True, exist_ok=True)
        atomic.write_text(out / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))

    # plain containers (not ListConfig) so checkpoints load with torch.load(weights_only=True)
    datamodule = instantiate(cfg.data, _convert_="all")
    module_cfg = cast(dict[str, Any], OmegaConf.to_container(cfg.module, resolve=True))
    init_from = module_cfg.pop("init_from", None)
    module = instantiate(module_cfg, _convert_="all")
    if init_from and not cfg.get("ckpt_path"):  # a resumed run has its own weights
        init_weights(module, init_from)
        log.info("initialised the network from %s (weights only)", init_from)
    if cfg.get("ckpt_path"):
        check_resumable(cfg.ckpt_path, module)
    callbacks = instantiate_group(cfg.get("callbacks"))
    loggers = instantiate_group(cfg.get("logger"))
    trainer: L.Trainer = instantiate(
        cfg.trainer, callbacks=callbacks, logger=loggers or False, plugins=[AtomicCheckpointIO()]
    )
    if cfg.get("ckpt_path") and first_process():
        _keep_csv_history(trainer.loggers)
    hparams = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    for logger in trainer.loggers:
        logger.log_hyperparams(hparams)
    module.provenance = Provenance(
        train_command=shlex.join(["python", "train.py", *_overrides()]),
        config_hash=config_hash(hparams),
    )

    try:
        trainer.fit(module, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"))
    except TrainingDiverged as error:
        _record(
            cfg, {"status": "diverged", "error": error.one_line(), **_checkpoint_paths(trainer)}
        )
        raise
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items() if v.numel() == 1}
    paths = _checkpoint_paths(trainer)
    best, _ = _checkpoints(trainer)
    if best is not None and best.best_model_score is not None:
        metrics["val/acc_best"] = float(best.best_model_score)
    if cfg.get("test"):
        tested = trainer.test(module, datamodule=datamodule, ckpt_path=paths["best_checkpoint"])
        metrics.update({k: float(v) for k, v in (tested[0] if tested else {}).items()})
    return {"metrics": metrics, **paths}


def _remove_refused_run(cfg: DictConfig, error: BaseException) -> bool:
    """A single run refused for bad input (a :class:`~pegg.errors.UserError`: a data file, a
    checkpoint) before it wrote a checkpoint, into a folder this process created: the folder is
    removed whole, so the refusal leaves nothing behind. Returns whether it was."""
    out = output_dir(cfg)
    if _is_multirun() or user_error_in(error) is None or not created_by_this_process(out):
        return False
    if any((out / "checkpoints").glob("*.ckpt")):
        return False
    shutil.rmtree(out, ignore_errors=True)
    return True


def train(cfg: DictConfig) -> float:
    """Hydra task: fit one configuration, record ``result.json`` and return the objective.

    A non-finite loss ends the run with status ``diverged`` (and the checkpoints written before
    it, all finite); any other error with ``failed``. In a multirun such a job is recorded and
    the sweep goes on, so the sweep's table shows the cell instead of losing the row; single
    runs raise. A refused run folder records nothing (it holds another run's records).
    """
    try:
        result = fit(cfg)
    except RunFolderInUse:
        raise
    except TrainingDiverged as error:  # recorded by fit
        if _is_multirun():
            log.error("run diverged, recorded in %s: %s", output_dir(cfg) / RESULT_FILE, error)
            return float("nan")
        raise
    except Exception as error:
        if _remove_refused_run(cfg, error):
            raise
        failure = {
            "status": "failed",
            "error": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc(),
        }
        try:
            _record(cfg, failure)
        except atomic.DiskFull as unrecorded:  # the run's own error is the one to report
            log.error("the failure could not be recorded: %s", unrecorded)
        if _is_multirun():
            log.error("run failed, recorded in %s: %s", output_dir(cfg) / RESULT_FILE, error)
            return float("nan")
        raise
    _record(cfg, {"status": "ok", **result})
    objective = str(cfg.get("objective", "val/acc"))
    metrics = result["metrics"]
    value = metrics.get(f"{objective}_best", metrics.get(objective, float("nan")))
    log.info("%s = %.4f; outputs in %s", objective, value, output_dir(cfg))
    return float(value)
