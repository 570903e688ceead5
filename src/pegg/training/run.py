"""The work behind ``train.py`` and ``eval.py``: compose objects from a config and run them."""

from __future__ import annotations

import logging
import traceback
from pathlib import Path
from typing import Any

import lightning as L
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from pegg.training import results
from pegg.training.checks import validate_train_config
from pegg.training.results import RESULT_FILE, output_dir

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


def _record(cfg: DictConfig, payload: dict[str, Any]) -> Path:
    """Write ``result.json`` (status, metrics, overrides) into the run's output folder."""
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
        return _fit(cfg)
    finally:
        _finish_wandb()


def _fit(cfg: DictConfig) -> dict[str, Any]:
    validate_train_config(cfg)
    L.seed_everything(cfg.seed, workers=True)
    out = output_dir(cfg)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))

    # plain containers (not ListConfig) so checkpoints load with torch.load(weights_only=True)
    datamodule = instantiate(cfg.data, _convert_="all")
    module = instantiate(cfg.module, _convert_="all")
    callbacks = instantiate_group(cfg.get("callbacks"))
    loggers = instantiate_group(cfg.get("logger"))
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    hparams = OmegaConf.to_container(cfg, resolve=True)
    for logger in trainer.loggers:
        logger.log_hyperparams(hparams)

    trainer.fit(module, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"))
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items() if v.numel() == 1}
    checkpoint = trainer.checkpoint_callback
    best_path = getattr(checkpoint, "best_model_path", "") or None
    if checkpoint is not None and checkpoint.best_model_score is not None:
        metrics["val/acc_best"] = float(checkpoint.best_model_score)
    if cfg.get("test"):
        tested = trainer.test(module, datamodule=datamodule, ckpt_path=best_path and "best")
        metrics.update({k: float(v) for k, v in (tested[0] if tested else {}).items()})
    return {
        "metrics": metrics,
        "best_checkpoint": best_path,
        "last_checkpoint": getattr(checkpoint, "last_model_path", None),
    }


def train(cfg: DictConfig) -> float:
    """Hydra task: fit one configuration, record ``result.json`` and return the objective.

    In a multirun a failing job is recorded as failed (with its error) and the sweep goes on, so
    the sweep's table shows a failed cell instead of losing the row; single runs raise.
    """
    try:
        result = fit(cfg)
    except Exception as error:
        _record(
            cfg,
            {
                "status": "failed",
                "error": f"{type(error).__name__}: {error}",
                "traceback": traceback.format_exc(),
            },
        )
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
