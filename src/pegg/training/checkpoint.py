"""Loading a trained :class:`~pegg.training.module.GraspModule` from its checkpoint, and writing
one for a module that was not trained by Lightning (imported weights).

A checkpoint holds the module's hyperparameters (model options, loss, modality, input size) and
its weights; the network is rebuilt from the model registry, never unpickled. ``pretrained:<name>``
names a checkpoint shipped with pegg (:mod:`pegg.models.shipped`).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch
from lightning.pytorch.plugins.io import TorchCheckpointIO

from pegg import atomic
from pegg.errors import CheckpointError, ConfigError
from pegg.models.shipped import PREFIX, PretrainedError, pretrained_card, resolve_checkpoint
from pegg.scale import SCALE_KEY, TrainingScale
from pegg.training.module import GraspModule

__all__ = [
    "AtomicCheckpointIO",
    "check_checkpoint",
    "check_resumable",
    "checkpoint_scale",
    "init_weights",
    "load_module",
    "read_checkpoint",
    "save_checkpoint",
    "write_torch",
]

#: The hyperparameters every ``GraspModule`` checkpoint holds (what evaluation reads first).
REQUIRED_HPARAMS = ("model", "modality", "input_size")

#: What any message about a bad checkpoint says was expected.
EXPECTED = "expected a GraspModule checkpoint written by pegg training (checkpoints/*.ckpt)"

#: What resuming needs besides the weights (Lightning's training state).
TRAINING_STATE = ("epoch", "global_step", "optimizer_states", "loops")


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


def read_checkpoint(
    path: str | Path, key: str = "ckpt_path", map_location: str | torch.device = "cpu"
) -> dict[str, Any]:
    """The contents of the ``GraspModule`` checkpoint ``path`` names (a file, or
    ``pretrained:<name>``), read with ``torch.load(weights_only=True)``.

    A missing file is a ``ConfigError`` naming ``key``; a file that is corrupt, truncated, not a
    Lightning checkpoint, or one of another model (no ``GraspModule`` hyperparameters) a
    :class:`~pegg.errors.CheckpointError` naming the file and what was expected.
    """
    file = check_checkpoint(path, key)
    try:
        state = torch.load(file, map_location=map_location, weights_only=True)
    except Exception:
        raise CheckpointError(
            f"{key}={str(file)!r} is not a readable checkpoint (corrupt, truncated, or holding "
            f"objects other than tensors and plain values); {EXPECTED}"
        ) from None
    if not isinstance(state, dict) or not isinstance(state.get("state_dict"), dict):
        raise CheckpointError(
            f"{key}={str(file)!r} is a PyTorch file but not a Lightning checkpoint (no "
            f"'state_dict'); {EXPECTED}"
        )
    hparams = state.get("hyper_parameters")
    missing = [k for k in REQUIRED_HPARAMS if not isinstance(hparams, dict) or k not in hparams]
    if missing:
        raise CheckpointError(
            f"{key}={str(file)!r} is a checkpoint of another model (its hyper-parameters lack "
            f"{', '.join(missing)}); {EXPECTED}"
        )
    return state


def _load_weights(module: GraspModule, state: dict[str, Any], key: str, path: Any) -> None:
    """``module.load_state_dict`` of the checkpoint's weights; a ``CheckpointError`` naming
    the file when they do not fit the network (another model or other options)."""
    try:
        module.load_state_dict(state["state_dict"])
    except RuntimeError as error:
        lines = [line.strip() for line in str(error).splitlines()[1:] if line.strip()]
        name = module.hparams["model"]["name"]
        raise CheckpointError(
            f"{key}={str(path)!r}: its weights do not fit model {name!r} "
            f"with these options ({lines[0][:160] if lines else error}); {EXPECTED} for the same "
            "model settings"
        ) from None


def checkpoint_scale(state: Mapping[str, Any], path: str | Path) -> TrainingScale | None:
    """The training scale a checkpoint records (its ``pegg_scale`` entry; for a shipped
    ``pretrained:<name>`` without one, its model card's), or ``None``."""
    where = f"{path}: {SCALE_KEY}"
    if SCALE_KEY in state:
        return TrainingScale.from_json(state[SCALE_KEY], where)
    if str(path).startswith(PREFIX):
        card = pretrained_card(str(path)[len(PREFIX) :])
        if SCALE_KEY in card:
            return TrainingScale.from_json(card[SCALE_KEY], where)
    return None


def load_module(
    path: str | Path, map_location: str | torch.device = "cpu", key: str = "ckpt_path"
) -> GraspModule:
    """The ``GraspModule`` saved in the Lightning checkpoint at ``path`` (or the shipped
    ``pretrained:<name>``, :mod:`pegg.models.shipped`), on ``map_location``.

    The network is rebuilt from the model registry with the checkpoint's hyperparameters, then
    given its weights. Its ``hparams`` give what the network expects: ``modality``,
    ``input_size`` (pixels), ``model`` (registry options) and ``detection`` (peak-detection
    settings). A bad file is one :class:`~pegg.errors.CheckpointError` (see
    :func:`read_checkpoint`).
    """
    state = read_checkpoint(path, key)
    hparams = state["hyper_parameters"]
    try:
        module = GraspModule(**hparams)
    except (TypeError, ValueError) as error:
        raise CheckpointError(
            f"{key}={str(path)!r}: its hyper-parameters do not build a GraspModule ({error}); "
            f"{EXPECTED}"
        ) from None
    _load_weights(module, state, key, path)
    module.training_scale = checkpoint_scale(state, path)
    return module.to(torch.device(map_location))


def check_resumable(path: str | Path, module: GraspModule, key: str = "ckpt_path") -> None:
    """Refuse, before training starts, a checkpoint a run cannot continue from: a bad file
    (see :func:`read_checkpoint`), one without Lightning's training state (a shipped network,
    weights only), or one whose weights do not fit the configured ``module``."""
    state = read_checkpoint(path, key)
    missing = [k for k in TRAINING_STATE if k not in state]
    if missing:
        raise CheckpointError(
            f"{key}={str(path)!r} holds no training state ({', '.join(missing)} missing): it can "
            "be evaluated but a run cannot resume from it; resume from a run's "
            "checkpoints/last.ckpt"
        )
    _load_weights(module, state, key, path)


def init_weights(module: GraspModule, source: str | Path, key: str = "module.init_from") -> None:
    """Start ``module`` from the weights of the checkpoint ``source`` (a file or
    ``pretrained:<name>``): weights only (fine-tuning), no optimiser state, epoch, schedule or
    training scale; a :class:`~pegg.errors.CheckpointError` naming ``key`` when they do not fit
    the configured network."""
    _load_weights(module, read_checkpoint(source, key), key, source)


def save_checkpoint(
    module: GraspModule,
    path: str | Path,
    overwrite: bool = False,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``module`` as a Lightning checkpoint (weights, hyperparameters and the ``extra``
    top-level entries, plain data only) that :func:`load_module` reads like a trained one; it
    holds no training state, so a run cannot resume from it (:func:`check_resumable`).

    Written atomically (:func:`write_torch`), with the umask's mode. Raises
    ``FileExistsError`` for an existing ``path`` unless ``overwrite``.
    """
    path = Path(path)
    if path.exists() and (path.is_dir() or not overwrite):
        raise FileExistsError(f"{path} exists" + ("" if path.is_dir() else "; not overwritten"))
    checkpoint = {
        "pytorch-lightning_version": pl.__version__,
        "state_dict": module.state_dict(),
        "hyper_parameters": dict(module.hparams),
        **({} if module.training_scale is None else {SCALE_KEY: module.training_scale.to_json()}),
        **(extra or {}),
    }
    return write_torch(checkpoint, path)


def write_torch(obj: Any, path: str | Path) -> Path:
    """``torch.save(obj)`` into ``path`` atomically (:mod:`pegg.atomic`): serialised in memory
    first, so a full disk reports the checkpoint's exact size and the old file stays whole."""
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return atomic.write_bytes(path, buffer.getbuffer())


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning's checkpoint writer (``Trainer(plugins=[...])``) saving through
    :func:`write_torch`: ``last.ckpt`` and ``best.ckpt`` are replaced whole, via a temporary file
    in their own folder. (Lightning's own writes into ``$TMPDIR`` and moves the file over the old
    one, a copy when ``$TMPDIR`` is another filesystem, so a kill or a full disk in the copy
    destroyed the previous checkpoint.)"""

    def save_checkpoint(
        self, checkpoint: dict[str, Any], path: Any, storage_options: Any = None
    ) -> None:
        if storage_options is not None:
            raise TypeError(
                "AtomicCheckpointIO.save_checkpoint takes no storage_options, got "
                f"{storage_options!r}"
            )
        write_torch(checkpoint, path)
