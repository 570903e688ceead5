"""Configuration checks that stop a run before any work, with a message saying what to change.

The rules themselves live where their knowledge does (the modality in :mod:`pegg.data.normalise`,
the model's inputs in :mod:`pegg.models.registry`); the ``config_*`` functions here ask them and
turn a refusal into a :class:`~pegg.errors.ConfigError` naming the config key.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from pegg.data.normalise import MODALITIES, channels_for, check_modality
from pegg.errors import ConfigError
from pegg.models.registry import (
    ModelInputError,
    available_models,
    check_in_channels,
    check_input_size,
)
from pegg.training.config_checks import check_train_values


def config_modality(modality: Any, key: str = "data.modality") -> str:
    """``modality`` checked by :func:`pegg.data.normalise.check_modality`, its refusal as a
    ``ConfigError`` naming ``key``."""
    try:
        return check_modality(modality)
    except ValueError:
        raise ConfigError(
            f"{key}={modality!r} is not a modality; expected one of {tuple(MODALITIES)}"
        ) from None


def config_in_channels(in_channels: Any, modality: str, key: str = "model.in_channels") -> int:
    """:func:`pegg.models.check_in_channels` of a config (``data.modality``), its refusal as a
    ``ConfigError`` naming ``key``."""
    try:
        return check_in_channels(in_channels, modality, modality_key="data.modality")
    except ModelInputError as err:
        raise ConfigError(f"{key}={err}") from None


def config_input_size(size: Any, model_name: str, key: str = "data.input_size") -> int:
    """:func:`pegg.models.check_input_size` of a config: the model must be registered and take
    squares of side ``size`` (pixels); a refusal is a ``ConfigError`` naming ``key``."""
    if model_name not in available_models():
        raise ConfigError(
            f"model.name={model_name!r} is not a model; expected one of {available_models()}"
        )
    try:
        return check_input_size(model_name, size)
    except ModelInputError as err:
        raise ConfigError(f"{key}={err}") from None


def check_data_root(data_cfg: DictConfig) -> None:
    """Real datasets must exist; the synthetic one is generated on first use, so only its parent
    folder must be creatable."""
    root = Path(str(data_cfg.root)).expanduser()
    if "Synthetic" in str(data_cfg.get("_target_", "")):
        return
    if not root.is_dir():
        raise ConfigError(
            f"data.root={str(root)!r} does not exist or is not a folder; point data.root at your "
            "copy of the dataset (see docs/datasets.md, 'The datasets', for the expected layout)"
        )


def check_checkpoint_matches(hparams: Mapping[str, Any], modality: str | None) -> None:
    """Refuse data of another modality than the checkpoint's network was trained on."""
    trained = hparams.get("modality")
    if modality is not None and trained is not None and modality != trained:
        raise ConfigError(
            f"data.modality={modality!r} but the checkpoint was trained with modality {trained!r} "
            f"({channels_for(trained)} input channels); use modality={trained} or another "
            "checkpoint"
        )


def init_from(cfg: DictConfig) -> str | None:
    """The checkpoint ``module.init_from`` starts the network from (``None``: random)."""
    module = cfg.get("module")
    source = module.get("init_from") if module is not None else None
    return None if source is None else str(source)


def validate_train_config(cfg: DictConfig) -> None:
    """All checks of a training config; raises :class:`ConfigError` on the first problem."""
    check_train_values(cfg)
    modality = config_modality(cfg.data.modality)
    config_in_channels(cfg.model.get("in_channels"), modality)
    config_input_size(cfg.data.input_size, str(cfg.model.name))
    check_data_root(cfg.data)
    for key, source in (("ckpt_path", cfg.get("ckpt_path")), ("module.init_from", init_from(cfg))):
        if source:
            from pegg.training.checkpoint import read_checkpoint  # lazily: it loads Lightning

            check_checkpoint_matches(read_checkpoint(source, key)["hyper_parameters"], modality)
