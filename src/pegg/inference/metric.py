"""Grasps at the network's training scale on any camera: metric-scale tiled prediction.

Given the frame's intrinsics, :func:`predict_metric`

1. fits the working plane to the whole frame's depth, skipping its holes
   (:func:`pegg.inference.plane.fit_plane`), unless it is given (a robot that knows its
   camera's pose knows the table's plane: :class:`pegg.control.ClosedLoopGrasper`);
2. resamples the region (the frame, a ``roi`` or a workspace mask's box) so that one pixel
   covers the network's training metres per pixel (:class:`pegg.scale.TrainingScale`) at the
   plane's z-depth under the region's centre (:mod:`pegg.inference.tiling`);
   (depth holes are filled on the resampled canvas: :func:`_depth_canvas`);
3. covers it with overlapping tiles of the network's input (every point of the region lies
   ``min_distance`` pixels inside some tile, where peaks are allowed), normalised each as a
   training crop (``pegg.data.normalise.make_input``) and run as one batch;
4. decodes them with :func:`pegg.detection.predict_grasps`, maps them back to frame pixels
   (the exact inverse of step 2), keeps those centred in the region, gives each its camera-frame
   centre (the median depth of the 5 x 5 window, :func:`pegg.camera.robust_depth`) and its
   opening and jaw size in metres (``px * depth / fx``), and suppresses grasps closer than
   ``min_distance`` input pixels in metres (greedily, best first).

With ``jaws`` (a :class:`pegg.inference.jaws.JawCheck`; :class:`GraspPredictor` passes the
default one unless told not to) step 4 first checks every candidate's fingers against the depth
frame (:func:`pegg.inference.jaws.check_jaws`): openings widen until both fingers come down
beside the object, and grasps that cannot be executed are dropped, so that the next peak takes
their place. Each tile then gives ``max(4 k, k + 8)`` candidates instead of ``k``. The ranking
without the check (the network's openings alone, from the same candidates) is kept beside it
(:attr:`MetricPrediction.unchecked`).

``depth_input="height"`` gives the network, instead of the z-depth, each point's distance
from the camera along the plane's normal (its height above the plane, up to a constant that
the normalisation removes): the input of a camera looking straight down, whatever the camera's
tilt. Whether it beats today's input has not been measured yet.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from pegg.camera import PinholeCamera, robust_depth
from pegg.data.normalise import make_input, needs_depth, needs_rgb
from pegg.detection import detect_outputs
from pegg.geometry import Grasps
from pegg.inference.errors import FrameSizeError, InputError, IntrinsicsError
from pegg.inference.images import apply_depth_holes
from pegg.inference.jaws import JawCheck, check_jaws
from pegg.inference.plane import Plane, fit_plane
from pegg.inference.tiling import Tiling, check_region, resample, suppress
from pegg.models import GraspMaps
from pegg.scale import TrainingScale

__all__ = [
    "DEPTH_INPUTS",
    "METRIC_STAGES",
    "MetricPrediction",
    "check_frame",
    "check_intrinsics",
    "predict_metric",
]

DEPTH_INPUTS = ("depth", "height")
"""What the depth channel holds: the z-depth (as in training) or the height above the plane."""
METRIC_STAGES = ("plane", "resample", "tiles", "network", "merge")
"""The timed stages of :func:`predict_metric`: hole filling and plane fit, resampling to the
network's scale, cutting and normalising the tiles, the network on the batch, decoding and
merging the grasps."""


def check_frame(rgb: np.ndarray | None, depth: np.ndarray | None) -> None:
    """Refuse (:class:`FrameSizeError`) a depth image of another size than the colour image."""
    if rgb is not None and depth is not None and rgb.shape[:2] != depth.shape[:2]:
        raise FrameSizeError(
            f"depth is {depth.shape[1]}x{depth.shape[0]} but the colour image is "
            f"{rgb.shape[1]}x{rgb.shape[0]}; they must be registered images of one camera"
        )


def check_intrinsics(camera: PinholeCamera, shape: tuple[int, int]) -> PinholeCamera:
    """``camera`` if it can describe a frame of ``shape`` (H, W): focal lengths > 0, the
    principal point inside the frame, the same image size; else :class:`IntrinsicsError`."""
    height, width = int(shape[0]), int(shape[1])
    fx, fy, cx, cy = (float(v) for v in (camera.fx, camera.fy, camera.cx, camera.cy))
    if not (math.isfinite(fx) and math.isfinite(fy) and fx > 0 and fy > 0):
        raise IntrinsicsError(f"intrinsics fx {fx:g}, fy {fy:g}: focal lengths must be > 0 px")
    if not (0 <= cx <= width - 1 and 0 <= cy <= height - 1):
        raise IntrinsicsError(
            f"intrinsics principal point (cx {cx:g}, cy {cy:g}) lies outside the "
            f"{width}x{height} frame"
        )
    if (int(camera.height), int(camera.width)) != (height, width):
        raise IntrinsicsError(
            f"intrinsics describe a {camera.width}x{camera.height} image but the frame is "
            f"{width}x{height}"
        )
    return camera


@dataclass
class MetricPrediction:
    """One frame's grasps at metric scale, best first.

    ``grasps``: frame pixels (numpy; centres (row, col), angles rad, openings and jaw sizes
    px, quality); ``centres_m`` ``(N, 3)``: camera-frame centres (metres; x right, y down, z
    forward); ``depth_m``, ``openings_m``, ``jaws_m`` ``(N,)`` metres; ``plane``: the fitted
    working plane; ``tiling``: how the frame became the tiles; ``frame_m_per_px``: metres per
    frame pixel at the plane under the region's centre; ``scale``: the network's;
    ``timings``: seconds per stage (:data:`METRIC_STAGES`); ``quality``: the tiles'
    post-processed quality maps ``(T, S, S)``; ``counts``: the tiles' grasps
    (``tile_grasps``), those centred outside the region (``outside_region``) and those closer
    than the suppression distance to a better one (``duplicates``).
    """

    grasps: Grasps
    centres_m: np.ndarray
    depth_m: np.ndarray
    openings_m: np.ndarray
    jaws_m: np.ndarray
    plane: Plane
    tiling: Tiling
    frame_m_per_px: float
    scale: TrainingScale
    timings: dict[str, float] = field(default_factory=dict)
    quality: np.ndarray | None = None
    counts: dict[str, int] = field(default_factory=dict)
    unchecked: Grasps | None = None

    def records(self) -> list[dict[str, Any]]:
        """One dict per grasp: rank, frame pixels, degrees and metres (``pegg-predict``'s)."""
        g = self.grasps
        return [
            {
                "rank": i + 1,
                "row": float(g.centers[i, 0]),
                "col": float(g.centers[i, 1]),
                "angle_rad": float(g.angles[i]),
                "angle_deg": math.degrees(float(g.angles[i])),
                "opening_px": float(g.openings[i]),
                "jaw_px": float(g.jaws[i]),
                "quality": float(g.quality[i]) if g.quality is not None else math.nan,
                "depth_m": float(self.depth_m[i]),
                "x_m": float(self.centres_m[i, 0]),
                "y_m": float(self.centres_m[i, 1]),
                "z_m": float(self.centres_m[i, 2]),
                "opening_m": float(self.openings_m[i]),
                "jaw_m": float(self.jaws_m[i]),
            }
            for i in range(len(g))
        ]


def _network_depth(depth: np.ndarray, camera: PinholeCamera, plane: Plane, kind: str) -> np.ndarray:
    """The depth channel's source (module docstring): z-depth or distance along the normal."""
    if kind == "depth":
        return depth
    rows, cols = np.indices(depth.shape)
    return (camera.back_project(rows, cols, depth) @ plane.normal).astype(np.float32)


def _depth_canvas(
    depth: np.ndarray,
    valid: np.ndarray,
    camera: PinholeCamera,
    plane: Plane,
    tiling: Tiling,
    kind: str,
    holes: str = "fill",
) -> np.ndarray:
    """The depth channel on the tiling's canvas, holes treated there: the valid pixels are
    resampled with their weights (a canvas pixel mostly of holes is a hole) and the canvas's
    holes inpainted (``holes="fill"``, :func:`~pegg.inference.images.apply_depth_holes`) or
    left at zero (``keep``: :mod:`pegg.data.holes`), at the network's scale instead of the
    frame's (the same for the Python API and ``pegg-predict``)."""
    if valid.all():
        canvas = resample(depth, tiling, True)
    else:
        valid_f = valid.astype(np.float32)
        weighted = cv2.merge([np.where(valid, depth, 0.0).astype(np.float32), valid_f])
        summed, weight = cv2.split(resample(weighted, tiling, True))
        canvas = np.where(weight > 0.5, summed / np.maximum(weight, 1e-6), 0.0)
        canvas = apply_depth_holes(canvas.astype(np.float32), holes)
        if holes == "keep" and kind == "height":  # a hole has no height: zero, as its depth
            height = _network_depth(canvas, tiling.camera(camera), plane, kind)
            return np.where(canvas > 0, height, 0.0).astype(np.float32)
    return _network_depth(canvas, tiling.camera(camera), plane, kind)


def _concat(found: list[Grasps]) -> Grasps:
    return Grasps(
        np.concatenate([g.centers for g in found]).reshape(-1, 2),
        np.concatenate([g.angles for g in found]),
        np.concatenate([g.openings for g in found]),
        np.concatenate([g.jaws for g in found]),
        np.concatenate([g.quality for g in found]),
    )


def predict_metric(
    maps: Callable[[np.ndarray], GraspMaps],
    modality: str,
    input_size: int,
    scale: TrainingScale,
    rgb: np.ndarray | None,
    depth: np.ndarray | None,
    camera: PinholeCamera,
    roi: tuple[int, int, int, int] | None = None,
    workspace_mask: np.ndarray | None = None,
    k: int = 1,
    min_distance: int = 20,
    threshold: float | None = 0.2,
    depth_input: str = "depth",
    seed: int = 0,
    tie_tolerance: float = 0.0,
    jaws: JawCheck | None = None,
    holes: str = "fill",
    plane: Plane | None = None,
    on_tiling: Callable[[Tiling], None] | None = None,
) -> MetricPrediction:
    """The best ``k`` grasps of a frame at the network's ``scale`` (module docstring).

    ``maps``: the network (inputs ``(B, C, S, S)`` -> raw maps) of ``modality`` and input side
    ``input_size``; ``rgb`` ``(H, W, 3)`` uint8 (when the modality uses it); ``depth``
    ``(H, W)`` z-depth metres (always: the plane comes from it; holes are zero or NaN and are
    filled as ``pegg-predict`` fills them); ``camera``: the frame's intrinsics; ``roi``
    ``(x, y, w, h)`` and/or a boolean ``workspace_mask`` ``(H, W)`` limit the grasp centres;
    ``jaws``: the jaw clearance check (module docstring), ``None`` for the network's openings;
    ``holes``: the network's depth hole rule (:mod:`pegg.data.holes`); ``plane``: the working
    plane when it is known (camera frame, e.g. from a robot's camera pose), fitted to the depth
    when ``None``; ``on_tiling``: called with the tiling before the network runs (a simulated
    network that labels each tile from the scene needs it).
    """
    if depth is None:
        raise InputError("depth=: metric-scale prediction needs the depth image (the plane)")
    if depth_input not in DEPTH_INPUTS:
        raise InputError(f"depth_input={depth_input!r}: expected one of {', '.join(DEPTH_INPUTS)}")
    if needs_rgb(modality) and rgb is None:
        raise InputError(f"modality {modality!r} needs rgb=; got None")
    check_frame(rgb, depth)
    check_intrinsics(camera, depth.shape)
    region, box = check_region(depth.shape, roi, workspace_mask)
    t0 = time.perf_counter()
    valid = np.isfinite(depth) & (depth > 0)
    if not valid.any():
        raise InputError("depth: the depth image has no valid (positive) pixel")
    if plane is None:
        plane = fit_plane(depth, camera, seed=seed)  # the whole frame (skipping holes)
    centre = (box[0] + (box[2] - 1) / 2, box[1] + (box[3] - 1) / 2)
    frame_m_per_px = float(plane.depth_at(camera, *centre)) / camera.fx
    stride = max(input_size - 2 * min_distance, input_size // 4)
    tiling = Tiling.plan(box, frame_m_per_px / scale.m_per_px, input_size, stride)
    t1 = time.perf_counter()
    d_canvas = (
        _depth_canvas(depth, valid, camera, plane, tiling, depth_input, holes)
        if needs_depth(modality)
        else None
    )
    c_canvas = resample(rgb, tiling) if needs_rgb(modality) and rgb is not None else None
    t2 = time.perf_counter()
    d_tiles = None if d_canvas is None else tiling.tiles(d_canvas)
    c_tiles = None if c_canvas is None else tiling.tiles(c_canvas)
    x = np.stack(
        [
            make_input(
                None if d_tiles is None else d_tiles[i],
                None if c_tiles is None else c_tiles[i],
                modality,
            )
            for i in range(len(tiling.starts))
        ]
    )
    t3 = time.perf_counter()
    if on_tiling is not None:
        on_tiling(tiling)
    raw = maps(x)
    t4 = time.perf_counter()
    candidates = k if jaws is None else max(4 * k, k + 8)
    detection = detect_outputs(
        raw,
        k=candidates,
        min_distance=min_distance,
        threshold=threshold,
        tie_tolerance=tie_tolerance,
    )
    per_tile = detection.grasps
    found = _concat([tiling.grasps_to_frame(g.numpy(), i) for i, g in enumerate(per_tile)])
    assert found.quality is not None, "predict_grasps scores every grasp"
    rows, cols = found.centers[:, 0], found.centers[:, 1]
    r, c = np.rint(rows).astype(int), np.rint(cols).astype(int)
    inside = (r >= 0) & (r < depth.shape[0]) & (c >= 0) & (c < depth.shape[1])
    inside[inside] = region[r[inside], c[inside]]
    keep = np.flatnonzero(inside)
    z = np.array([robust_depth(depth, rows[i], cols[i]) for i in keep], dtype=np.float64)
    in_hole = ~np.isfinite(z)  # a centre in a hole: the depth of the plane there
    z[in_hole] = plane.depth_at(camera, rows[keep][in_hole], cols[keep][in_hole])
    centres = camera.back_project(rows[keep], cols[keep], z).reshape(-1, 3)
    quality = found.quality[keep]
    radius = min_distance * scale.m_per_px
    counts = {"tile_grasps": len(found), "outside_region": len(found) - len(keep)}
    unchecked = None
    if jaws is None:
        chosen = suppress(centres, quality, radius)
        counts["duplicates"] = len(keep) - len(chosen)
    else:
        first = suppress(centres, quality, radius)[:k]
        unchecked = Grasps(*(getattr(found, f)[keep[first]] for f in found.__dataclass_fields__))
        candidates_found = Grasps(*(getattr(found, f)[keep] for f in found.__dataclass_fields__))
        result = check_jaws(candidates_found, depth, camera, plane, jaws)
        found.openings[keep[result.keep]] = result.openings_px
        chosen = result.keep[suppress(centres[result.keep], quality[result.keep], radius)]
        counts.update(
            duplicates=len(result.keep) - len(chosen),
            jaws_not_raised=result.not_raised,
            jaws_blocked=result.blocked,
        )
    index = chosen[:k]  # positions in keep
    order = keep[index]
    grasps = Grasps(*(getattr(found, f)[order] for f in found.__dataclass_fields__))
    t5 = time.perf_counter()
    z = z[index]
    return MetricPrediction(
        grasps,
        centres[index],
        z,
        grasps.openings * z / camera.fx,
        grasps.jaws * z / camera.fx,
        plane,
        tiling,
        frame_m_per_px,
        scale,
        dict(zip(METRIC_STAGES, np.diff([t0, t1, t2, t3, t4, t5]).tolist(), strict=True)),
        detection.quality.detach().cpu().numpy(),
        counts,
        unchecked,
    )
