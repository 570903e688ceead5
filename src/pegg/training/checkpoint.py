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
from pegg.card import CARD_KEY, NetworkCard, Provenance, config_hash
from pegg.data.holes import HOLE_RULES
from pegg.data.jacquard import DEPTH_KINDS
from pegg.detection import PeakSettings
from pegg.errors import CheckpointError, ConfigError, note
from pegg.models.shipped import PREFIX, PretrainedError, resolve_checkpoint
from pegg.scale import SCALE_KEY, TrainingScale
from pegg.training.module import GraspModule

__all__ = [
    "AtomicCheckpointIO",
    "check_checkpoint",
    "card_from_config",
    "check_resumable",
    "checkpoint_card",
    "init_weights",
    "load_module",
    "read_card",
    "read_checkpoint",
    "save_checkpoint",
    "upgrade_checkpoint",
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


def _run_config(path: Path) -> tuple[Path, dict[str, Any] | None]:
    """The Hydra config file of the training run that wrote checkpoint ``path``
    (``<run>/checkpoints/<name>.ckpt`` beside ``<run>/.hydra/config.yaml``) and its contents
    (``None`` when there is none or it does not read as a mapping)."""
    config = path.parent.parent / ".hydra" / "config.yaml"
    if not config.is_file():
        return config, None
    import yaml

    try:
        loaded = yaml.safe_load(config.read_text())
    except (OSError, yaml.YAMLError):
        return config, None
    return config, loaded if isinstance(loaded, dict) else None


def _train_command(config_file: Path) -> str | None:
    """``python train.py <overrides>`` from the run's ``.hydra/overrides.yaml``, if readable."""
    import shlex

    import yaml

    try:
        overrides = yaml.safe_load((config_file.parent / "overrides.yaml").read_text())
    except (OSError, yaml.YAMLError):
        return None
    if not isinstance(overrides, list):
        return None
    return shlex.join(["python", "train.py", *map(str, overrides)])


def card_from_config(
    hparams: Mapping[str, Any],
    config: Mapping[str, Any] | None,
    scale: Any = None,
    provenance: Provenance | None = None,
    where: str = "checkpoint",
) -> NetworkCard:
    """The card of a network with ``GraspModule`` hyperparameters ``hparams``, trained with
    the Hydra ``config`` (a plain mapping; ``None``: unknown) at training ``scale`` (a
    :meth:`TrainingScale.to_json` dict or ``None``): depth and hole rule from ``data.depth``
    and ``data.holes`` (a stereo-depth config that names no hole rule trained with its holes at
    zero, ``keep``; no config: perfect depth, ``fill``)."""
    data = config.get("data") if config is not None else None
    data = data if isinstance(data, Mapping) else {}
    depth = str(data["depth"]) if data.get("depth") in DEPTH_KINDS else "perfect"
    holes = str(data["holes"]) if data.get("holes") in HOLE_RULES else None
    if holes is None:
        holes = "keep" if depth == "stereo" else "fill"
    model = dict(hparams["model"])
    return NetworkCard(
        model=str(model["name"]),
        modality=str(hparams["modality"]),
        input_size=int(hparams["input_size"]),
        options={k: v for k, v in model.items() if k not in ("name", "in_channels")},
        scale=None if scale is None else TrainingScale.from_json(scale, f"{where}: {SCALE_KEY}"),
        depth=depth,
        holes=holes,
        detection=PeakSettings.from_json(dict(hparams.get("detection") or {}), "detection"),
        provenance=provenance or Provenance(),
    )


def _card_from_run_folder(state: Mapping[str, Any], path: Path) -> tuple[NetworkCard, str]:
    """The card of a checkpoint that carries none (:func:`card_from_config` of its
    hyperparameters, its ``pegg_scale`` entry and its run folder's Hydra config), and a note
    saying where it came from."""
    config_file, config = _run_config(path)
    imported = state.get("imported_from")
    if isinstance(imported, Mapping):
        source = f"imported from {imported.get('source', 'released weights')}"
    else:
        source = "trained"
    provenance = Provenance(
        train_command=_train_command(config_file) if config is not None else None,
        config_hash=config_hash(config) if config is not None else None,
        source=source,
    )
    card = card_from_config(
        state["hyper_parameters"], config, state.get(SCALE_KEY), provenance, str(path)
    )
    if config is not None:
        told = (
            f"made one from its run folder's {config_file} (depth {card.depth}, holes {card.holes})"
        )
    else:
        told = (
            f"no run folder beside it ({config_file}): assuming depth {card.depth}, "
            f"holes {card.holes}"
        )
    return card, told


_NOTED: set[str] = set()


def checkpoint_card(
    state: Mapping[str, Any], path: str | Path, key: str = "ckpt_path"
) -> NetworkCard:
    """The network card of checkpoint contents ``state`` read from ``path``: its ``pegg_card``
    entry; for a file written without one, the card of its run folder
    (:func:`_card_from_run_folder`), with one ``pegg: note:`` line per file and process that
    says so and how to write it into the file (``pegg-ckpt upgrade``)."""
    if CARD_KEY in state:
        return NetworkCard.from_json(state[CARD_KEY], f"{key}={str(path)!r}: {CARD_KEY}")
    file = Path(str(path))
    card, told = _card_from_run_folder(state, file)
    if str(file) not in _NOTED:
        _NOTED.add(str(file))
        note(f"{file} carries no network card; {told}; `pegg-ckpt upgrade {file}` writes it in")
    return card


def read_card(path: str | Path, key: str = "ckpt_path") -> NetworkCard:
    """The network card of the checkpoint ``path`` names (a file or ``pretrained:<name>``),
    without building its network (:func:`checkpoint_card`)."""
    return checkpoint_card(read_checkpoint(path, key), path, key)


def upgrade_checkpoint(path: str | Path) -> tuple[NetworkCard, bool]:
    """Write the card of checkpoint ``path`` into the file, in place and atomically
    (:func:`write_torch`): the card its run folder gives (:func:`checkpoint_card`); the
    top-level ``pegg_scale`` entry it replaces is dropped, everything else kept. Returns the
    card and whether the file changed (``False``: it already carried one)."""
    if str(path).startswith(PREFIX):
        raise CheckpointError(f"{path}: a shipped network carries its card already")
    path = Path(path).expanduser()
    state = read_checkpoint(path, "FILE")
    if CARD_KEY in state:
        return checkpoint_card(state, path, "FILE"), False
    card, _ = _card_from_run_folder(state, path)
    module = GraspModule(**state["hyper_parameters"])
    module.take_card(card, str(path))  # the card describes this network
    state = {k: v for k, v in state.items() if k != SCALE_KEY}
    state[CARD_KEY] = card.to_json()
    write_torch(state, path)
    return card, True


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
    module.take_card(checkpoint_card(state, path, key), f"{key}={str(path)!r}")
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
    card; a :class:`~pegg.errors.CheckpointError` naming ``key`` when they do not fit the
    configured network."""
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
        CARD_KEY: module.card().to_json(),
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
