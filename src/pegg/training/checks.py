"""Configuration checks that stop a run before any work, with a message saying what to change."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from pegg.data.normalise import MODALITIES, channels_for
from pegg.data.normalise import check_modality as check_known_modality
from pegg.errors import ConfigError
from pegg.models.shipped import PretrainedError, resolve_checkpoint
from pegg.training.config_checks import check_train_values


def check_modality(modality: Any, key: str = "data.modality") -> str:
    """:func:`pegg.data.normalise.check_modality`; refuses with a ``ConfigError`` naming ``key``."""
    try:
        return check_known_modality(modality)
    except ValueError:
        raise ConfigError(
            f"{key}={modality!r} is not a modality; expected one of {tuple(MODALITIES)}"
        ) from None


def check_in_channels(in_channels: Any, modality: str, key: str = "model.in_channels") -> None:
    """``in_channels`` follows from the modality; an explicit value must agree with it."""
    if in_channels is not None and in_channels != channels_for(modality):
        raise ConfigError(
            f"{key}={in_channels!r} contradicts data.modality={modality!r} "
            f"({channels_for(modality)} input channels); leave {key} unset"
        )


def check_input_size(
    size: Any, model_name: str, multiple: int, key: str = "data.input_size"
) -> int:
    if not isinstance(size, int) or isinstance(size, bool) or size <= 0:
        raise ConfigError(f"{key}={size!r} must be a positive integer number of pixels")
    if size % multiple:
        lower, upper = size - size % multiple, size - size % multiple + multiple
        raise ConfigError(
            f"{key}={size} does not suit model {model_name!r}: input sides must be multiples of "
            f"{multiple} (try {lower or multiple} or {upper})"
        )
    return size


def check_data_root(data_cfg: DictConfig) -> None:
    """Real datasets must exist; the synthetic one is generated on first use, so only its parent
    folder must be creatable."""
    root = Path(str(data_cfg.root)).expanduser()
    if "Synthetic" in str(data_cfg.get("_target_", "")):
        return
    if not root.is_dir():
        raise ConfigError(
            f"data.root={str(root)!r} does not exist or is not a folder; point data.root at your "
            "copy of the dataset (see README.md, 'Datasets', for the expected layout)"
        )


def input_multiple(model_name: str) -> int:
    """The side multiple a registered model needs (1 when any side works)."""
    from pegg.models import available_models, get_model_class

    if model_name not in available_models():
        raise ConfigError(
            f"model.name={model_name!r} is not a model; expected one of {available_models()}"
        )
    return int(getattr(get_model_class(model_name), "input_multiple", 1))


def check_checkpoint(ckpt_path: Any, key: str = "ckpt_path") -> Path:
    """The checkpoint file ``ckpt_path`` names (a path, or ``pretrained:<name>`` for a shipped
    network); a ``ConfigError`` naming ``key`` if there is none or a shipped one is damaged."""
    try:
        path = resolve_checkpoint(str(ckpt_path))
    except PretrainedError as err:
        raise ConfigError(f"{key}: {err}") from err
    if not path.is_file():
        raise ConfigError(f"{key}={str(path)!r} is not a checkpoint file")
    return path


def check_checkpoint_matches(hparams: dict, modality: str | None) -> None:
    """Refuse data of another modality than the checkpoint's network was trained on."""
    trained = hparams.get("modality")
    if modality is not None and trained is not None and modality != trained:
        raise ConfigError(
            f"data.modality={modality!r} but the checkpoint was trained with modality {trained!r} "
            f"({channels_for(trained)} input channels); use modality={trained} or another "
            "checkpoint"
        )


def validate_train_config(cfg: DictConfig) -> None:
    """All checks of a training config; raises :class:`ConfigError` on the first problem."""
    check_train_values(cfg)
    modality = check_modality(cfg.data.modality)
    check_in_channels(cfg.model.get("in_channels"), modality)
    name = str(cfg.model.name)
    check_input_size(cfg.data.input_size, name, input_multiple(name))
    check_data_root(cfg.data)
    if cfg.get("ckpt_path"):
        from pegg.training.checkpoint import read_checkpoint  # lazily: it loads torch

        check_checkpoint_matches(read_checkpoint(cfg.ckpt_path)["hyper_parameters"], modality)
