"""Released weights as a pegg checkpoint: ``import_weights(path) -> GraspModule`` and
``save_checkpoint``, the work behind ``pegg-import``.

The checkpoint is Lightning's format (``state_dict`` + ``hyper_parameters``), so ``eval.py
ckpt_path=...``, ``python -m pegg.sim --ckpt ...`` and ``GraspModule.load_from_checkpoint`` take
it like a trained one; its ``imported_from`` entry records the source file, its sha256, its format
and what its release folder's name says.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch

from pegg.data.normalise import MODALITIES, channels_for
from pegg.models.released import ReleasedWeights, read_released
from pegg.training.checks import ConfigError, check_input_size, check_modality, input_multiple
from pegg.training.module import GraspModule

__all__ = ["IMPORT_KEY", "check_output", "import_weights", "save_checkpoint"]

#: Checkpoint entry holding where imported weights came from.
IMPORT_KEY = "imported_from"


def _modality(released: ReleasedWeights, modality: str | None) -> str:
    channels = released.model["in_channels"]
    if modality is None:
        matching = [m for m, n in MODALITIES.items() if n == channels]
        if not matching:
            raise ConfigError(
                f"{released.source}: the network takes {channels} input channels, which is no "
                f"modality ({', '.join(f'{m} = {n}' for m, n in MODALITIES.items())})"
            )
        return matching[0]
    check_modality(modality, key="modality")
    if channels_for(modality) != channels:
        raise ConfigError(
            f"modality={modality!r} has {channels_for(modality)} input channels but the network "
            f"of {released.source} takes {channels}"
        )
    return modality


def _input_size(released: ReleasedWeights, input_size: int | None) -> tuple[int, str]:
    """The input side (pixels) and where it comes from."""
    if input_size is not None:
        size, origin = input_size, "given"
    elif "input_size" in released.folder:
        size, origin = released.folder["input_size"], "the release folder's name"
    else:
        size, origin = released.default_input_size, "the original training script's default"
    name = released.model["name"]
    return check_input_size(size, name, input_multiple(name), key="input_size"), origin


def import_weights(
    path: str | Path,
    model: str | None = None,
    modality: str | None = None,
    input_size: int | None = None,
) -> GraspModule:
    """A ``GraspModule`` (eval mode) holding released weights (``pegg.models.read_released``).

    ``model``, ``modality`` (``d``, ``rgb``, ``rgbd``) and ``input_size`` (pixels) override what
    is detected: the network from the file, the modality from its input channels, the size from
    the release folder's name (PEGG-Net) or the original training script's default. The module's
    ``imported_from`` attribute records the provenance that ``save_checkpoint`` writes.
    Raises ``ReleasedWeightsError`` for a file it cannot use, ``ConfigError`` for an option.
    """
    released = read_released(path, model)
    modality = _modality(released, modality)
    size, origin = _input_size(released, input_size)
    module = GraspModule(model=released.model, modality=modality, input_size=size)
    module.net.load_state_dict(released.state_dict, strict=True)
    module.imported_from = {
        "source": str(Path(path).resolve()),
        "sha256": released.sha256,
        "format": released.format,
        "network": released.title,
        "input_size_from": origin,
        **{f"folder_{k}": v for k, v in released.folder.items()},
    }
    return module.eval()


def check_output(out: str | Path, force: bool = False) -> Path:
    """``out`` as a checkpoint path to write; refuses a folder, or an existing file unless
    ``force``."""
    out = Path(out)
    if out.is_dir():
        raise ConfigError(f"--out {out} is a folder; give the checkpoint's file name")
    if out.exists() and not force:
        raise ConfigError(f"--out {out} exists; pass --force to overwrite it")
    return out


def save_checkpoint(module: GraspModule, out: str | Path, force: bool = False) -> Path:
    """Write ``module`` as a Lightning checkpoint at ``out``, atomically (a temporary file in the
    same folder, then renamed): an error leaves nothing behind and no half-written file."""
    out = check_output(out, force)
    checkpoint: dict[str, Any] = {
        "epoch": 0,
        "global_step": 0,
        "pytorch-lightning_version": pl.__version__,
        "state_dict": module.state_dict(),
        "hyper_parameters": dict(module.hparams),
        IMPORT_KEY: dict(getattr(module, "imported_from", {})),
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(checkpoint, f)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out
