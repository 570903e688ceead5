"""A grasp network together with what its inputs must be: the torch side of prediction and export.

:func:`load_network` accepts a ``GraspModule`` checkpoint file, a ``GraspModule`` or a bare
registered network (``pegg.models.build_model``) and returns a :class:`Network`: the
``nn.Module`` plus its registry name, options, modality and input size, so that the predictor
builds the same inputs as training and an export can record them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from torch import nn

from pegg.data.holes import HOLE_RULES
from pegg.data.normalise import MODALITIES, channels_for, check_modality
from pegg.inference.errors import InputError
from pegg.models import ModelInputError, get_model_class
from pegg.models import check_input_size as check_input_size_of
from pegg.models.registry import available_models
from pegg.scale import TrainingScale

__all__ = [
    "DEPTHS",
    "Network",
    "check_input_size",
    "choose_depth",
    "load_network",
    "model_name_of",
    "training_config",
    "training_depth",
    "training_holes",
]


@dataclass
class Network:
    """A grasp network ``net`` (evaluation mode) returning ``GraspMaps``, and its inputs.

    ``model``: registry name; ``options``: its ``build_model`` options (without
    ``in_channels``); ``modality``: ``d``, ``rgb`` or ``rgbd``; ``input_size``: side (pixels) of
    the square input it runs at; ``source``: where it came from (a checkpoint path or a
    description); ``scale``: the metres per input pixel it was trained at (:mod:`pegg.scale`;
    ``None`` when its checkpoint does not record one).
    """

    net: nn.Module
    model: str
    modality: str
    input_size: int
    options: dict[str, Any] = field(default_factory=dict)
    source: str = "in-memory module"
    scale: TrainingScale | None = None

    @property
    def in_channels(self) -> int:
        return channels_for(self.modality)

    @property
    def input_multiple(self) -> int:
        """Input sides must be multiples of this (the model's ``input_multiple``)."""
        return int(getattr(get_model_class(self.model), "input_multiple", 1))


def model_name_of(net: nn.Module) -> str:
    """The registry name of ``net``'s class (``InputError`` for an unregistered network)."""
    for name in available_models():
        if type(net) is get_model_class(name):
            return name
    raise InputError(
        f"{type(net).__name__} is not a registered grasp network; expected one of "
        f"{', '.join(available_models())} (pegg.models.build_model)"
    )


def check_input_size(size: Any, model: str, what: str = "input size") -> int:
    """``size`` (pixels) if ``model`` takes it (:func:`pegg.models.check_input_size`); a refusal
    is an ``InputError`` naming ``what``."""
    try:
        return check_input_size_of(model, size)
    except ModelInputError as err:
        raise InputError(f"{what} {err}") from None


def _load_checkpoint(source: str | Path) -> Any:
    """The ``GraspModule`` of a checkpoint file or ``pretrained:<name>``; a bad one is a
    ``pegg.errors.CheckpointError`` naming it."""
    from pegg.training.checkpoint import load_module  # lazily: training loads Lightning

    return load_module(source, key="checkpoint")


def _from_module(module: Any) -> tuple[nn.Module, str, dict, str, int]:
    hp = module.hparams
    options = {k: v for k, v in dict(hp["model"]).items() if k not in ("name", "in_channels")}
    return module.net, str(hp["model"]["name"]), options, str(hp["modality"]), int(hp["input_size"])


def load_network(
    source: str | Path | nn.Module,
    modality: str | None = None,
    input_size: int | None = None,
) -> Network:
    """The network of ``source``: a checkpoint path (or ``pretrained:<name>``), a
    ``GraspModule`` or a registered network.

    A checkpoint or ``GraspModule`` brings its modality and input size (``input_size``
    overrides the size; ``modality`` must agree). A bare network takes ``modality`` (default:
    the one with its number of input channels) and needs ``input_size``.
    """
    scale = None
    if isinstance(source, (str, Path)):
        module = _load_checkpoint(source)
        net, model, options, trained, size = _from_module(module)
        origin, scale = str(source), module.training_scale
    elif isinstance(source, nn.Module) and hasattr(source, "hparams") and hasattr(source, "net"):
        net, model, options, trained, size = _from_module(source)
        origin, scale = "in-memory GraspModule", getattr(source, "training_scale", None)
    elif isinstance(source, nn.Module):
        net, model, options, origin = source, model_name_of(source), {}, "in-memory module"
        channels = int(getattr(source, "in_channels", 0))
        by_channels = [m for m, c in MODALITIES.items() if c == channels]
        guess = modality or (by_channels[0] if by_channels else None)
        if guess is None:
            raise InputError(f"{type(source).__name__}: give modality= (d, rgb or rgbd)")
        trained = guess
        if input_size is None:
            raise InputError(
                f"{type(source).__name__}: give input_size= (pixels) for a bare network"
            )
        size = int(input_size)
    else:
        raise InputError(
            f"expected a checkpoint path, a GraspModule or a grasp network; got "
            f"{type(source).__name__}"
        )
    if modality is not None and check_modality(modality) != trained:
        raise InputError(
            f"{origin}: the network takes modality {trained!r} "
            f"({channels_for(trained)} channels), not {modality!r}"
        )
    size = check_input_size(input_size if input_size is not None else size, model)
    channels = int(getattr(net, "in_channels", channels_for(trained)))
    if channels != channels_for(trained):
        raise InputError(
            f"{origin}: the network has {channels} input channels but modality {trained!r} "
            f"has {channels_for(trained)}"
        )
    return Network(net.eval(), model, trained, size, options, origin, scale)


DEPTHS = ("perfect", "stereo")
"""The depth images a network can be trained on (``data.depth``): rendered or stereo-like."""
_DEFAULT_DEPTH = "perfect"


def _depth_in(config: Any) -> str | None:
    """``data.depth`` of a training config (a mapping), if it names one of :data:`DEPTHS`."""
    data = config.get("data") if isinstance(config, dict) else None
    depth = data.get("depth") if isinstance(data, dict) else None
    return depth if depth in DEPTHS else None


def _run_config(path: Path) -> dict | None:
    """The Hydra config of the training run that wrote checkpoint ``path``
    (``<run>/checkpoints/<name>.ckpt`` beside ``<run>/.hydra/config.yaml``), if there is one."""
    config = path.parent.parent / ".hydra" / "config.yaml"
    if not config.is_file():
        return None
    import yaml

    try:
        loaded = yaml.safe_load(config.read_text())
    except (OSError, yaml.YAMLError):
        return None
    return loaded if isinstance(loaded, dict) else None


def training_config(source: str | Path | None) -> dict | None:
    """The training config (a mapping) of the network of ``source``: ``pretrained:<name>``
    (the shipped card's ``config``), a checkpoint file (the ``.hydra/config.yaml`` of the run
    folder it was written in), or an export (the checkpoint's it was exported from); ``None``
    when it cannot be found or ``source`` is ``None`` (e.g. the simulated oracle)."""
    if source is None:
        return None
    text = str(source)
    from pegg.models.shipped import PREFIX, pretrained_card

    if text.startswith(PREFIX):
        config = pretrained_card(text[len(PREFIX) :]).get("config")
        return config if isinstance(config, dict) else None
    path = Path(text).expanduser()
    if path.suffix in (".onnx", ".xml") or path.is_dir():
        from pegg.inference.export import read_metadata  # export imports this module

        try:
            origin = read_metadata(path).get("source")
        except InputError:
            return None
        return training_config(origin) if origin and origin != text else None
    return _run_config(path)


def training_depth(source: str | Path | None) -> str:
    """The depth (``perfect`` or ``stereo``) the network of ``source`` was trained on: its
    training config's ``data.depth`` (:func:`training_config`); ``perfect`` (the data configs'
    default) when the config cannot be found."""
    return _depth_in(training_config(source)) or _DEFAULT_DEPTH


def training_holes(source: str | Path | None) -> str:
    """The depth hole rule (:data:`pegg.data.holes.HOLE_RULES`) the network of ``source`` was
    trained under: its training config's ``data.holes``. A Jacquard-layout config without the
    key (a run from before the rule) read stereo depth with its holes at zero: ``keep``; any
    other, or no config at all (imported weights, a bare checkpoint), ``fill`` (Cornell is
    always inpainted, perfect depth has no holes, and a real sensor's holes are best filled)."""
    config = training_config(source)
    data = config.get("data") if isinstance(config, dict) else None
    if not isinstance(data, dict):
        return "fill"
    rule = data.get("holes")
    if rule in HOLE_RULES:
        return str(rule)
    return "keep" if data.get("depth") == "stereo" else "fill"


def choose_depth(choice: str, source: str | Path | None) -> str:
    """The depth to run a network with: ``choice`` (``perfect`` / ``stereo``), or for ``auto``
    the one it was trained on (:func:`training_depth`)."""
    if choice == "auto":
        return training_depth(source)
    if choice not in DEPTHS:
        raise InputError(f"depth {choice!r}: expected auto, {' or '.join(DEPTHS)}")
    return choice
