"""The parallel-jaw gripper every part of pegg is made for: one record of its numbers.

The labeller sizes grasp labels by it (:mod:`pegg.labeller`), the plausibility score judges
predicted openings against it (:mod:`pegg.plausibility`), the jaw check of the metric path
measures its fingers against the depth (:mod:`pegg.inference.metric.jaws`), and the simulator builds
its fingers from it (:mod:`pegg.sim.robot`). A network's card records the gripper its training
labels were made for (:mod:`pegg.card`).

The label range (``min_opening_m`` to ``max_opening_m``, contacts plus ``margin_m`` on each
side) defines the synthetic labels, so its numbers are those the generator has always used;
everything else derives from it (``docs/protocol.md``, "The gripper"):

- the fingers open to :attr:`Gripper.full_opening_m` (widest label plus a margin on each side);
- a predicted opening is plausible within one margin of the label range
  (:attr:`Gripper.plausible_openings_m`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

__all__ = ["CORNELL_LAYOUT_GRIPPER", "Gripper", "GripperError"]


class GripperError(ValueError):
    """A gripper record with a missing, unknown or impossible field."""


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper, metres and degrees.

    ``min_opening_m`` / ``max_opening_m``: the narrowest and widest opening a grasp label may
    have (contacts plus ``margin_m`` on each side); ``jaw_m``: the jaw's size across the grasp
    axis; ``finger_m``: a finger's thickness along it; ``friction_deg``: the half-angle of the
    friction cone; ``table_tolerance_m``: how far above the table a pixel still counts as table.
    """

    min_opening_m: float = 0.01
    max_opening_m: float = 0.08
    jaw_m: float = 0.02
    margin_m: float = 0.005
    finger_m: float = 0.008
    friction_deg: float = 20.0
    table_tolerance_m: float = 0.003

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.default is None:  # an optional size, derived when unset
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
                raise GripperError(f"gripper {f.name}={value!r}: expected a number >= 0")
        if not 0 < self.min_opening_m < self.max_opening_m:
            raise GripperError(
                f"gripper openings {self.min_opening_m:g}-{self.max_opening_m:g} m: expected "
                "0 < min_opening_m < max_opening_m"
            )

    @property
    def full_opening_m(self) -> float:
        """How far the fingers open (metres): ``max_opening_m`` plus ``margin_m`` on each side,
        so that the widest labelled grasp still opens wider than its label before closing."""
        return self.max_opening_m + 2 * self.margin_m

    @property
    def plausible_openings_m(self) -> tuple[float, float]:
        """The openings (metres) a predicted grasp may have and still be plausible: the label
        range widened by one ``margin_m`` on each side (a label is its contacts plus a margin,
        so a prediction one margin tighter or wider still closes on the same contacts)."""
        return self.min_opening_m - self.margin_m, self.max_opening_m + self.margin_m

    def to_json(self) -> dict[str, float]:
        """The fields (not the derived openings), as manifests and network cards record them."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: Any, where: str = "gripper") -> Gripper:
        """The gripper of a :meth:`to_json` mapping; :class:`GripperError` naming ``where`` and
        the field otherwise."""
        names = [f.name for f in fields(cls)]
        if not isinstance(data, Mapping):
            raise GripperError(f"{where}: expected an object with {', '.join(names)}; got {data!r}")
        unknown = sorted(set(data) - set(names))
        missing = [n for n in names if n not in data]
        if unknown or missing:
            what = f"unknown field {unknown[0]!r}" if unknown else f"no field {missing[0]!r}"
            raise GripperError(f"{where}: {what} (expected {', '.join(names)})")
        try:
            return cls(**{n: data[n] for n in names})
        except GripperError as error:
            raise GripperError(f"{where}: {error}") from None


CORNELL_LAYOUT_GRIPPER = Gripper(margin_m=0.01)
"""The gripper the synthetic Cornell-layout sets are labelled for (``pegg-synth --format
cornell``): the same gripper with a 10 mm margin on each side of the contacts."""
