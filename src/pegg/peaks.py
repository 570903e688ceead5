"""The protocol's peak detection settings (``docs/protocol.md`` section 5), in one place and
without imports, so that a command can show them in its ``--help`` before it loads torch;
:mod:`pegg.detection` finds the peaks with them."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["MIN_DISTANCE_PX", "THRESHOLD", "TOP_K", "PeakSettings"]

MIN_DISTANCE_PX = 20
"""The protocol's minimum distance between peaks, pixels (``docs/protocol.md`` section 5)."""
THRESHOLD = 0.2
"""The protocol's lowest peak quality (``docs/protocol.md`` section 5)."""
TOP_K = 5
"""How many grasps the closed-loop controller and ``pegg-predict`` keep by default: the best
five (``docs/protocol.md`` sections 5 and 9); evaluation uses the single best."""


@dataclass(frozen=True)
class PeakSettings:
    """Peak detection settings: ``min_distance`` (pixels), ``threshold`` (lowest quality;
    ``None``: the image minimum) and ``k`` (grasps per image); defaults of the protocol."""

    min_distance: int = MIN_DISTANCE_PX
    threshold: float | None = THRESHOLD
    k: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.min_distance, bool) or not isinstance(self.min_distance, int):
            raise ValueError(f"min_distance={self.min_distance!r}: expected whole pixels >= 0")
        if self.min_distance < 0:
            raise ValueError(f"min_distance={self.min_distance}: expected whole pixels >= 0")
        if self.threshold is not None and (
            isinstance(self.threshold, bool)
            or not isinstance(self.threshold, int | float)
            or not math.isfinite(self.threshold)
        ):
            raise ValueError(f"threshold={self.threshold!r}: expected a finite quality or null")
        if isinstance(self.k, bool) or not isinstance(self.k, int) or self.k < 1:
            raise ValueError(f"k={self.k!r}: expected a whole number >= 1")

    def to_json(self) -> dict[str, Any]:
        return {"min_distance": self.min_distance, "threshold": self.threshold, "k": self.k}

    @classmethod
    def from_json(cls, data: Any, where: str = "detection") -> PeakSettings:
        """The settings of a mapping with some of ``min_distance``, ``threshold``, ``k`` (the
        others default); a ``ValueError`` naming ``where`` and the field otherwise."""
        names = ("min_distance", "threshold", "k")
        if not isinstance(data, Mapping):
            raise ValueError(f"{where}: expected an object with {', '.join(names)}; got {data!r}")
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ValueError(f"{where}: unknown field {unknown[0]!r} (expected {', '.join(names)})")
        try:
            return cls(**{k: data[k] for k in names if k in data})
        except ValueError as error:
            raise ValueError(f"{where}.{error}") from None
