"""Released weights as a pegg checkpoint: ``import_weights(path) -> GraspModule`` and
``save_imported``, the work behind ``pegg-import``.

The checkpoint is Lightning's format (``state_dict`` + ``hyper_parameters``), so ``eval.py
ckpt_path=...``, ``python -m pegg.sim --ckpt ...`` and ``GraspModule.load_from_checkpoint`` take
it like a trained one; its ``imported_from`` entry records the source file, its sha256, its format
and what its release folder's name says, and its network card (:mod:`pegg.card`) how to run it:
the metres per input pixel the network was trained at (:mod:`pegg.scale`: given, or the nominal
value of the dataset the release folder names; Cornell when it names none, the lineage's
reference dataset), perfect depth with holes filled (the lineage's Cornell and Jacquard
training) and where it came from.
"""

from __future__ import annotations

from pathlib import Path

from pegg.card import Provenance
from pegg.data.normalise import MODALITIES, channels_for
from pegg.models.released import ReleasedWeights, read_released
from pegg.scale import TrainingScale, nominal_scale
from pegg.training.checkpoint import save_checkpoint
from pegg.training.checks import ConfigError, config_input_size, config_modality
from pegg.training.module import GraspModule

__all__ = ["IMPORT_KEY", "import_weights", "save_imported"]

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
    config_modality(modality, key="modality")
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
    return config_input_size(size, released.model["name"], key="input_size"), origin


def _scale(released: ReleasedWeights, scale: float | None, input_size: int) -> TrainingScale:
    """``scale`` (metres per input pixel) as given, else the lineage's nominal value."""
    if scale is not None:
        return TrainingScale.given(scale, "given with --scale")
    return nominal_scale(released.folder.get("dataset", "cornell"), input_size)


def import_weights(
    path: str | Path,
    model: str | None = None,
    modality: str | None = None,
    input_size: int | None = None,
    scale: float | None = None,
) -> GraspModule:
    """A ``GraspModule`` (eval mode) holding released weights (``pegg.models.read_released``).

    ``model``, ``modality`` (``d``, ``rgb``, ``rgbd``) and ``input_size`` (pixels) override what
    is detected: the network from the file, the modality from its input channels, the size from
    the release folder's name (PEGG-Net) or the original training script's default; ``scale``
    (metres per input pixel) the nominal training scale (module docstring). The module's
    ``imported_from`` attribute records the provenance that ``save_imported`` writes, its
    ``training_scale`` the scale.
    Raises ``ReleasedWeightsError`` for a file it cannot use, ``ConfigError`` for an option.
    """
    released = read_released(path, model)
    modality = _modality(released, modality)
    size, origin = _input_size(released, input_size)
    module = GraspModule(model=released.model, modality=modality, input_size=size)
    module.net.load_state_dict(released.state_dict, strict=True)
    module.training_scale = _scale(released, scale, size)
    module.provenance = Provenance(
        source=f"imported from {Path(path).resolve()} ({released.title})"
    )
    module.imported_from = {
        "source": str(Path(path).resolve()),
        "sha256": released.sha256,
        "format": released.format,
        "network": released.title,
        "input_size_from": origin,
        **{f"folder_{k}": v for k, v in released.folder.items()},
    }
    return module.eval()


def save_imported(module: GraspModule, out: str | Path, overwrite: bool = False) -> Path:
    """Write an imported module as a checkpoint at ``out`` with its ``imported_from`` entry and
    its card (``pegg.training.checkpoint.save_checkpoint``: atomic, no overwrite
    unless asked)."""
    return save_checkpoint(module, out, overwrite, {IMPORT_KEY: dict(module.imported_from)})
