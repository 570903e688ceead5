"""Grasp tracking across control cycles (``docs/protocol.md`` section 12).

At the start of an attempt the tracker takes the best grasp (the global quality maximum that
:func:`pegg.detection.detect_grasps` accepts as a peak); afterwards, among the ``k`` best peaks
it keeps the one nearest in the image to the previous grasp, so the target does not jump between
similar grasps. A frame without any peak keeps the last target and reports it lost.

:class:`GraspTracker` does this on maps in network-input pixels (the centred-crop pipeline);
:class:`MetricTracker` on the metric path's grasps in the world frame, by distance in metres,
which does not change as the camera descends and the image scale with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pegg.detection import THRESHOLD, TOP_K, detect_grasps
from pegg.geometry import Grasps

__all__ = ["GraspTracker", "MetricTracker", "TrackResult", "grasp_row"]


def grasp_row(grasps: Grasps, index: int) -> Grasps:
    """Grasp ``index`` of ``grasps`` as a :class:`~pegg.geometry.Grasps` of length 1."""
    part = slice(index, index + 1)
    quality = grasps.quality[part] if grasps.quality is not None else None
    return Grasps(
        grasps.centres[part],
        grasps.angles[part],
        grasps.openings[part],
        grasps.jaws[part],
        quality,
    )


@dataclass
class TrackResult:
    """One tracking step: the tracked grasp (length 1, ``None`` before any was seen), whether
    this frame had no peak (``lost``; the grasp is then the previous one) and the candidates
    (the ``k`` best peaks, best first) with the index of the chosen one (``-1`` when lost)."""

    grasp: Grasps | None
    lost: bool
    candidates: Grasps
    index: int


def _as_map(x: torch.Tensor) -> torch.Tensor:
    """A post-processed map ``(H, W)`` or ``(1, H, W)`` as ``(1, H, W)``."""
    x = torch.as_tensor(x)
    if x.dim() == 2:
        return x[None]
    if x.dim() == 3 and x.shape[0] == 1:
        return x
    raise ValueError(f"GraspTracker: expected one map (H, W) or (1, H, W); got {tuple(x.shape)}")


class GraspTracker:
    """Tracks one grasp over post-processed maps (``pegg.encoding.postprocess`` outputs).

    Args:
        k: number of best peaks considered after the first frame.
        min_distance: minimum peak spacing and border margin (pixels), as in ``detect_grasps``.
            Smaller than the metric's 20 px: two grasps closer than the spacing are one peak,
            the higher of the two in each frame, so a tracker with the metric's spacing jumps
            between neighbouring grasps (two faces of a cube) whenever their heights trade
            places, and the approach never settles.
        threshold: absolute quality threshold of a peak.
        window: after the first grasp, look for peaks only within ``window`` pixels (rows and
            columns) of the reference (:meth:`region`), ``None``: the whole frame. Peaks inside
            the window are the full frame's (same positions and values); the grasp is the one
            nearest the reference among the window's ``k`` best.
    """

    def __init__(
        self,
        k: int = TOP_K,
        min_distance: int = 8,
        threshold: float = THRESHOLD,
        window: int | None = None,
    ) -> None:
        if k < 1:
            raise ValueError(f"GraspTracker: k must be >= 1; got {k}")
        if window is not None and window < 1:
            raise ValueError(f"GraspTracker: window must be >= 1 pixel or None; got {window}")
        self.k = int(k)
        self.min_distance = int(min_distance)
        self.threshold = float(threshold)
        self.window = None if window is None else int(window)
        self.previous: Grasps | None = None

    def region(
        self, shape: tuple[int, int], reference: tuple[float, float] | None = None
    ) -> tuple[tuple[int, int], tuple[int, int]] | None:
        """The rows ``(top, bottom)`` and columns ``(left, right)`` (end excluded) of maps of
        ``shape`` to post-process this frame: the window around ``reference`` (default: the
        previous grasp) grown by ``min_distance``, so that every peak test inside the window
        sees its whole neighbourhood; ``None`` for the whole frame (no window, or no grasp
        yet)."""
        if self.window is None or self.previous is None:
            return None
        if reference is None:
            reference = tuple(float(v) for v in self.previous.centres[0])  # type: ignore[assignment]
        assert reference is not None
        reach = self.window + self.min_distance
        box = []
        for centre, size in zip(reference, shape, strict=True):
            low = max(int(round(centre)) - reach, 0)
            high = min(int(round(centre)) + reach + 1, int(size))
            if high - low <= 2 * self.min_distance:
                return None  # the window left the frame
            box.append((low, high))
        return box[0], box[1]

    def reset(self) -> None:
        """Forget the tracked grasp: the next frame takes the best grasp again."""
        self.previous = None

    def update(
        self,
        quality: torch.Tensor,
        angle: torch.Tensor,
        opening_px: torch.Tensor,
        reference: tuple[float, float] | None = None,
        origin: tuple[int, int] = (0, 0),
    ) -> TrackResult:
        """Track on one frame's maps ``(H, W)`` (quality, angle rad, ``opening_px``).

        ``reference`` ``(row, col)`` replaces the previous grasp's centre as the point to stay
        near (e.g. the previous world target projected into the current image of a moving
        camera); it is ignored before the first grasp. ``origin``: the frame pixel of the maps'
        first pixel when they are :meth:`region`'s cut (its ``(top, left)``).
        """
        candidates = detect_grasps(
            _as_map(quality),
            _as_map(angle),
            _as_map(opening_px),
            k=self.k,
            min_distance=self.min_distance,
            threshold=self.threshold,
        )[0]
        if any(origin):
            shift = torch.as_tensor(origin, dtype=candidates.centres.dtype)
            candidates = Grasps(
                candidates.centres + shift,
                candidates.angles,
                candidates.openings,
                candidates.jaws,
                candidates.quality,
            )
        if len(candidates) == 0:
            return TrackResult(self.previous, True, candidates, -1)
        index = 0
        if self.previous is not None:
            if reference is None:
                anchor = self.previous.centres[0].to(candidates.centres)
            else:
                anchor = torch.as_tensor(reference, dtype=candidates.centres.dtype)
            index = int(torch.linalg.vector_norm(candidates.centres - anchor, dim=1).argmin())
        self.previous = grasp_row(candidates, index)
        return TrackResult(self.previous, False, candidates, index)


class MetricTracker:
    """Tracks one grasp over the metric path's candidates (world positions, metres).

    The first frame takes the best candidate; afterwards, of the ``k`` best, the one nearest in
    metres to the reference (the current target, or the previous choice), so that the target
    stays on one object while the image scale changes with the camera's height. A nearest
    candidate farther than ``gate_m`` is not taken at once: the frame counts as lost (the
    target is kept) for up to ``patience`` frames in a row, then it is taken. Two grasps of one
    large object a few centimetres apart (two corners of a cube's top) otherwise trade places
    whenever one of them drops out of a frame, and the approach never settles; an object that
    was really moved is followed after ``patience`` frames.

    Args:
        k: number of best candidates considered after the first frame (the number the metric
            path is asked for).
        gate_m: the farthest a candidate may be from the reference to be taken at once
            (metres); ``None``: no gate.
        patience: frames in a row a candidate beyond the gate is refused.
    """

    def __init__(self, k: int = TOP_K, gate_m: float | None = 0.03, patience: int = 5) -> None:
        if k < 1:
            raise ValueError(f"MetricTracker: k must be >= 1; got {k}")
        if gate_m is not None and not gate_m > 0:
            raise ValueError(f"MetricTracker: gate_m must be > 0 or None; got {gate_m}")
        if patience < 0:
            raise ValueError(f"MetricTracker: patience must be >= 0; got {patience}")
        self.k = int(k)
        self.gate_m = None if gate_m is None else float(gate_m)
        self.patience = int(patience)
        self.previous: np.ndarray | None = None
        self.refused = 0

    def reset(self) -> None:
        """Forget the tracked grasp: the next frame takes the best candidate again."""
        self.previous = None
        self.refused = 0

    def update(
        self, positions_m: np.ndarray, reference_m: np.ndarray | None = None
    ) -> tuple[int, float]:
        """The index of the tracked candidate among ``positions_m`` ``(N, 3)`` (world metres,
        best first) and its distance (metres) to ``reference_m`` (default: the previous
        choice; ``nan`` on a first frame); ``(-1, distance)`` when none is taken (no
        candidate, ``nan``; or the nearest beyond the gate: lost, the previous choice kept)."""
        points = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)[: self.k]
        if not len(points):
            return -1, float("nan")
        anchor = self.previous if reference_m is None else np.asarray(reference_m, np.float64)
        if anchor is None:
            index, distance = 0, float("nan")
        else:
            distances = np.linalg.norm(points - anchor.reshape(1, 3), axis=1)
            index = int(np.argmin(distances))
            distance = float(distances[index])
            if self.gate_m is not None and distance > self.gate_m and self.refused < self.patience:
                self.refused += 1
                return -1, distance
        self.refused = 0
        self.previous = points[index].copy()
        return index, distance
