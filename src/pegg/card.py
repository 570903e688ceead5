"""The network card: everything needed to run a trained grasp network, carried with its weights.

A :class:`NetworkCard` travels inside every checkpoint (the ``pegg_card`` entry, written by
:meth:`pegg.training.module.GraspModule.on_save_checkpoint`, by ``pegg-import`` and in the shipped
networks) and inside every export's metadata (:mod:`pegg.inference.export.writer`), so a file copied
anywhere runs as it was trained. The predictor, evaluation, the simulator, the transfer benchmark
and export read the card and nothing else.

It holds:

- ``model``, ``options``: the registry name and its ``build_model`` options (no ``in_channels``);
- ``modality`` (``d``, ``rgb``, ``rgbd``) and ``input_size`` (pixels) it was trained with;
- ``scale``: metres per input pixel of its training data (:class:`pegg.scale.TrainingScale`,
  JSON key ``pegg_scale``; ``None`` when unknown);
- ``depth``: ``perfect`` or ``stereo`` depth images (:data:`pegg.data.jacquard.DEPTH_KINDS`);
- ``holes``: the depth hole rule, ``fill`` or ``keep`` (:mod:`pegg.data.holes`);
- ``normalisation``: the input function (:data:`NORMALISATION`);
- ``detection``: its peak-detection settings (:class:`pegg.detection.PeakSettings`);
- ``gripper``: the gripper its labels were made for (:class:`pegg.gripper.Gripper`);
- ``provenance``: the train and data commands, a hash of the training config and the pegg
  version that wrote the card (:class:`Provenance`).

:meth:`NetworkCard.from_json` validates every field and names the one that is wrong.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from pegg.data.holes import HOLE_RULES
from pegg.data.jacquard import DEPTH_KINDS
from pegg.data.normalise import MODALITIES
from pegg.detection import PeakSettings
from pegg.errors import CheckpointError
from pegg.gripper import Gripper, GripperError
from pegg.models.registry import ModelInputError, available_models, check_input_size
from pegg.provenance import pegg_version
from pegg.scale import SCALE_KEY, ScaleError, TrainingScale

__all__ = [
    "CARD_KEY",
    "CARD_VERSION",
    "NORMALISATION",
    "CardError",
    "NetworkCard",
    "Provenance",
    "config_hash",
]

CARD_KEY = "pegg_card"
"""The entry holding a card in checkpoints and export metadata."""
CARD_VERSION = 1
"""The version of the card's JSON layout."""
NORMALISATION = "pegg.data.normalise.make_input"
"""The one input normalisation pegg implements (``docs/protocol.md`` section 4)."""


class CardError(CheckpointError):
    """A network card with a missing or wrong field (the message names it)."""

    kind = "card error"


def config_hash(config: Mapping[str, Any]) -> str:
    """Hex sha256 of a training config (a plain mapping) as canonical JSON (sorted keys)."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class Provenance:
    """Where a network came from: ``train_command`` (``None`` for imported weights: see
    ``source``), ``data_command`` (``None`` when unknown), ``config_hash`` of its training
    config (:func:`config_hash`; ``None`` without one), ``pegg_version`` that wrote the card,
    ``source``: a one-line description (``trained``, ``imported from ...``)."""

    train_command: str | None = None
    data_command: str | None = None
    config_hash: str | None = None
    pegg_version: str = field(default_factory=pegg_version)
    source: str = "trained"

    def to_json(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_json(cls, data: Any, where: str) -> Provenance:
        names = [f.name for f in fields(cls)]
        _check_keys(data, names, where)
        for name in names:
            value = data[name]
            optional = name in ("train_command", "data_command", "config_hash")
            if not (isinstance(value, str) or (optional and value is None)):
                want = "a string or null" if optional else "a string"
                raise CardError(f"{where}.{name}: expected {want}; got {value!r}")
        return cls(**{n: data[n] for n in names})


def _check_keys(data: Any, names: list[str], where: str) -> None:
    if not isinstance(data, Mapping):
        raise CardError(f"{where}: expected an object with {', '.join(names)}; got {data!r}")
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise CardError(f"{where}: unknown field {unknown[0]!r} (expected {', '.join(names)})")
    missing = [n for n in names if n not in data]
    if missing:
        raise CardError(f"{where}: no field {missing[0]!r} (expected {', '.join(names)})")


_JSON_NAMES = {
    "format_version": "format_version",
    "model": "model",
    "options": "options",
    "modality": "modality",
    "input_size": "input_size",
    "scale": SCALE_KEY,
    "depth": "depth",
    "holes": "holes",
    "normalisation": "normalisation",
    "detection": "detection",
    "gripper": "gripper",
    "provenance": "provenance",
}


@dataclass(frozen=True)
class NetworkCard:
    """Everything needed to run a trained network (module docstring). Construction validates
    each field; a wrong one is a :class:`CardError` naming it."""

    model: str
    modality: str
    input_size: int
    options: Mapping[str, Any] = field(default_factory=dict)
    scale: TrainingScale | None = None
    depth: str = "perfect"
    holes: str = "fill"
    normalisation: str = NORMALISATION
    detection: PeakSettings = field(default_factory=PeakSettings)
    gripper: Gripper = field(default_factory=Gripper)
    provenance: Provenance = field(default_factory=Provenance)

    def __post_init__(self) -> None:
        where = "card"
        if self.model not in available_models():
            raise CardError(
                f"{where}.model={self.model!r}: expected one of {', '.join(available_models())}"
            )
        if not isinstance(self.options, Mapping) or "in_channels" in self.options:
            raise CardError(
                f"{where}.options={self.options!r}: expected the model's options without "
                "in_channels (it follows from the modality)"
            )
        if self.modality not in MODALITIES:
            raise CardError(
                f"{where}.modality={self.modality!r}: expected one of {', '.join(MODALITIES)}"
            )
        try:
            check_input_size(self.model, self.input_size)
        except ModelInputError as error:
            raise CardError(f"{where}.input_size={error}") from None
        if self.scale is not None and not isinstance(self.scale, TrainingScale):
            raise CardError(f"{where}.{SCALE_KEY}: expected a TrainingScale or null")
        if self.depth not in DEPTH_KINDS:
            raise CardError(
                f"{where}.depth={self.depth!r}: expected one of {', '.join(DEPTH_KINDS)}"
            )
        if self.holes not in HOLE_RULES:
            raise CardError(
                f"{where}.holes={self.holes!r}: expected one of {', '.join(HOLE_RULES)}"
            )
        if self.normalisation != NORMALISATION:
            raise CardError(
                f"{where}.normalisation={self.normalisation!r}: pegg implements only "
                f"{NORMALISATION!r}"
            )
        for name, kind in (
            ("detection", PeakSettings),
            ("gripper", Gripper),
            ("provenance", Provenance),
        ):
            if not isinstance(getattr(self, name), kind):
                raise CardError(f"{where}.{name}: expected a {kind.__name__}")
        # a plain, private copy, so the frozen card cannot change through a caller's dict
        object.__setattr__(self, "options", dict(self.options))

    def replace(self, **changes: Any) -> NetworkCard:
        """A copy with ``changes`` (validated like a new card)."""
        return replace(self, **changes)

    def to_json(self) -> dict[str, Any]:
        """The card as plain JSON data (``scale`` under the key ``pegg_scale``)."""
        return {
            "format_version": CARD_VERSION,
            "model": self.model,
            "options": json.loads(json.dumps(dict(self.options))),
            "modality": self.modality,
            "input_size": self.input_size,
            SCALE_KEY: None if self.scale is None else self.scale.to_json(),
            "depth": self.depth,
            "holes": self.holes,
            "normalisation": self.normalisation,
            "detection": self.detection.to_json(),
            "gripper": self.gripper.to_json(),
            "provenance": self.provenance.to_json(),
        }

    @classmethod
    def from_json(cls, data: Any, where: str = "card") -> NetworkCard:
        """The card of :meth:`to_json` data; a :class:`CardError` naming ``where`` and the
        field that is missing or wrong."""
        _check_keys(data, list(_JSON_NAMES.values()), where)
        if data["format_version"] != CARD_VERSION:
            raise CardError(
                f"{where}.format_version={data['format_version']!r}: this pegg reads version "
                f"{CARD_VERSION}"
            )
        try:
            scale = data[SCALE_KEY]
            card = cls(
                model=data["model"],
                options=data["options"],
                modality=data["modality"],
                input_size=data["input_size"],
                scale=None if scale is None else TrainingScale.from_json(scale, where),
                depth=data["depth"],
                holes=data["holes"],
                normalisation=data["normalisation"],
                detection=PeakSettings.from_json(data["detection"], f"{where}.detection"),
                gripper=Gripper.from_json(data["gripper"], f"{where}.gripper"),
                provenance=Provenance.from_json(data["provenance"], f"{where}.provenance"),
            )
        except (ScaleError, GripperError, ValueError) as error:
            if isinstance(error, CardError):
                text = str(error)
                raise CardError(text.replace("card.", f"{where}.", 1)) from None
            raise CardError(f"{where}: {error}") from None
        return card

    def describe(self) -> str:
        """A few lines for people (``pegg-predict --show-card``)."""
        options = ", ".join(f"{k} {v}" for k, v in self.options.items()) or "defaults"
        scale = "unknown" if self.scale is None else self.scale.describe()
        p, d, g = self.provenance, self.detection, self.gripper
        lines = [
            f"model: {self.model} ({options})",
            f"input: {self.modality}, {self.input_size} px, {self.normalisation}",
            f"depth: {self.depth}, holes: {self.holes}",
            f"scale: {scale}",
            f"detection: min_distance {d.min_distance} px, threshold {d.threshold}, k {d.k}",
            f"gripper: openings {1000 * g.min_opening_m:g}-{1000 * g.max_opening_m:g} mm, "
            f"jaw {1000 * g.jaw_m:g} mm",
            f"source: {p.source}",
            f"train command: {p.train_command or 'none recorded'}",
            f"data command: {p.data_command or 'none recorded'}",
            f"config sha256: {p.config_hash or 'none recorded'}",
            f"written by pegg {p.pegg_version}",
        ]
        return "\n".join(lines)
