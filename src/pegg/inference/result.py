"""What a prediction returns, on either path, and its records.

One type, :class:`Prediction`, for both ways a frame becomes grasps:

- the centred crop (no intrinsics): the frame's largest centred square resized to the input;
  :attr:`Prediction.input` holds the crop and the network's maps on it, and
  :attr:`Prediction.metric` is ``None``;
- the metric-scale search (with intrinsics, :mod:`pegg.inference.metric.grasps`):
  :attr:`Prediction.metric` holds the camera-frame points, openings in metres, the plane, the
  resampling and the checks' margins, and :attr:`Prediction.input` is ``None``.

Each field of either part is also an attribute of the prediction itself (``result.centres_m``,
``result.crop``); asking for one the path did not produce is an ``AttributeError`` that names
the path. :meth:`Prediction.records` is the one way a prediction becomes records (JSON, CSV,
the ROS adapter's poses).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from pegg.geometry import Grasps

if TYPE_CHECKING:
    import torch

    from pegg.inference.crop import InputCrop
    from pegg.inference.metric.plane import Plane
    from pegg.inference.metric.tiling import Tiling
    from pegg.models.blocks import GraspMaps
    from pegg.scale import TrainingScale

__all__ = ["InputMaps", "MetricFields", "Prediction"]


@dataclass
class InputMaps:
    """The centred-crop path's input and maps: ``input_grasps`` in network-input pixels
    (torch); ``maps``: the raw network maps ``(1, 1, S, S)``; ``quality``, ``angle`` (rad),
    ``opening_px`` (px): the post-processed maps ``(S, S)``; ``crop``: how the frame became
    the input."""

    input_grasps: Grasps
    maps: GraspMaps
    quality: torch.Tensor
    angle: torch.Tensor
    opening_px: torch.Tensor
    crop: InputCrop


@dataclass
class MetricFields:
    """The metric-scale search's fields, one entry per grasp where an array.

    ``centres_m`` ``(N, 3)``: camera-frame centres (metres; x right, y down, z forward);
    ``depth_m``, ``openings_m``, ``jaws_m`` ``(N,)`` metres; ``plane``: the working plane;
    ``tiling``: how the frame became the passes; ``frame_m_per_px``: metres per frame pixel at
    the plane under the region's centre; ``scale``: the network's; ``pass_quality``: the
    passes' post-processed quality maps ``(T, h, w)`` (``T = 1``: one pass over the canvas);
    ``unchecked``: the same candidates ranked without the checks; ``clearance_m`` and
    ``antipodal_deg``: each grasp's margins (:class:`pegg.executability.Executability`) where
    the executability checks ran; ``peak_distance_px``: the peaks' spacing and border band in
    input pixels."""

    centres_m: np.ndarray
    depth_m: np.ndarray
    openings_m: np.ndarray
    jaws_m: np.ndarray
    plane: Plane
    tiling: Tiling
    frame_m_per_px: float
    scale: TrainingScale
    pass_quality: np.ndarray | None = None
    unchecked: Grasps | None = None
    clearance_m: np.ndarray | None = None
    antipodal_deg: np.ndarray | None = None
    peak_distance_px: int | None = None


@dataclass
class Prediction:
    """One frame's grasps, best first, possibly none.

    ``grasps``: frame pixels (numpy; centres (row, col), angles rad, openings and jaw sizes px,
    quality); ``timings``: seconds per stage (the path's stages); ``counts``: candidates
    removed by each filter (the metric path's ``tile_grasps``, ``outside_region``,
    ``duplicates``, ``jaws_*``, ``exec_*``; empty on the centred crop); ``input``: the
    centred crop's part (:class:`InputMaps`); ``metric``: the metric search's
    (:class:`MetricFields`). Exactly one of the two parts is set.
    """

    grasps: Grasps
    timings: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    input: InputMaps | None = None
    metric: MetricFields | None = None

    def __post_init__(self) -> None:
        if (self.input is None) == (self.metric is None):
            raise ValueError("a Prediction has exactly one of input= (centred crop) and metric=")

    @property
    def path(self) -> str:
        """``"metric"`` or ``"crop"``: the path that made it."""
        return "metric" if self.metric is not None else "crop"

    def _input(self, name: str) -> InputMaps:
        if self.input is None:
            raise AttributeError(
                f"{name}: a metric-scale prediction has no centred-crop maps (see .metric)"
            )
        return self.input

    def _metric(self, name: str) -> MetricFields:
        if self.metric is None:
            raise AttributeError(
                f"{name}: a centred-crop prediction has no metric fields; predict with the "
                "camera's intrinsics"
            )
        return self.metric

    # the centred crop's part
    @property
    def input_grasps(self) -> Grasps:
        return self._input("input_grasps").input_grasps

    @property
    def maps(self) -> GraspMaps:
        return self._input("maps").maps

    @property
    def quality(self) -> torch.Tensor:
        return self._input("quality").quality

    @property
    def angle(self) -> torch.Tensor:
        return self._input("angle").angle

    @property
    def opening_px(self) -> torch.Tensor:
        return self._input("opening_px").opening_px

    @property
    def crop(self) -> InputCrop:
        return self._input("crop").crop

    # the metric search's part
    @property
    def centres_m(self) -> np.ndarray:
        return self._metric("centres_m").centres_m

    @property
    def depth_m(self) -> np.ndarray:
        return self._metric("depth_m").depth_m

    @property
    def openings_m(self) -> np.ndarray:
        return self._metric("openings_m").openings_m

    @property
    def jaws_m(self) -> np.ndarray:
        return self._metric("jaws_m").jaws_m

    @property
    def plane(self) -> Plane:
        return self._metric("plane").plane

    @property
    def tiling(self) -> Tiling:
        return self._metric("tiling").tiling

    @property
    def frame_m_per_px(self) -> float:
        return self._metric("frame_m_per_px").frame_m_per_px

    @property
    def scale(self) -> TrainingScale:
        return self._metric("scale").scale

    @property
    def pass_quality(self) -> np.ndarray | None:
        return self._metric("pass_quality").pass_quality

    @property
    def unchecked(self) -> Grasps | None:
        return self._metric("unchecked").unchecked

    @property
    def clearance_m(self) -> np.ndarray | None:
        return self._metric("clearance_m").clearance_m

    @property
    def antipodal_deg(self) -> np.ndarray | None:
        return self._metric("antipodal_deg").antipodal_deg

    @property
    def peak_distance_px(self) -> int | None:
        return self._metric("peak_distance_px").peak_distance_px

    def records(self) -> list[dict[str, Any]]:
        """One dict per grasp, best first: ``rank``, frame pixels (``row``, ``col``,
        ``opening_px``, ``jaw_px``), ``angle_rad``, ``angle_deg`` (anticlockwise on screen),
        ``quality``; on the metric path also ``depth_m``, the camera-frame point ``x_m``,
        ``y_m``, ``z_m``, ``opening_m``, ``jaw_m`` and, where the checks ran, ``clearance_m``
        and ``antipodal_deg``."""
        g = self.grasps
        if g.quality is None:
            raise ValueError("records: the grasps need their quality")
        rows: list[dict[str, Any]] = [
            {
                "rank": i + 1,
                "row": float(g.centres[i, 0]),
                "col": float(g.centres[i, 1]),
                "angle_rad": float(g.angles[i]),
                "angle_deg": math.degrees(float(g.angles[i])),
                "opening_px": float(g.openings[i]),
                "jaw_px": float(g.jaws[i]),
                "quality": float(g.quality[i]),
            }
            for i in range(len(g))
        ]
        m = self.metric
        if m is None:
            return rows
        margins = (
            {}
            if m.clearance_m is None or m.antipodal_deg is None
            else {"clearance_m": m.clearance_m, "antipodal_deg": m.antipodal_deg}
        )
        for i, row in enumerate(rows):
            row |= {
                "depth_m": float(m.depth_m[i]),
                "x_m": float(m.centres_m[i, 0]),
                "y_m": float(m.centres_m[i, 1]),
                "z_m": float(m.centres_m[i, 2]),
                "opening_m": float(m.openings_m[i]),
                "jaw_m": float(m.jaws_m[i]),
                **{name: float(values[i]) for name, values in margins.items()},
            }
        return rows
