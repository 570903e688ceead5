"""The closed-loop grasp controller: camera images in, a velocity command out, every cycle.

One :meth:`ClosedLoopGrasper.step` runs one of two pipelines (``pipeline=``):

``metric`` (the default; the same path as ``pegg-predict`` with intrinsics):

1. ``input``: the table plane in the camera frame comes from the camera's pose
   (:func:`~pegg.control.transforms.table_plane`; fitted to the depth only when ``table_z`` is
   ``None``); the frame is resampled to the network's training metres per pixel at that plane
   and cut into tiles (:func:`pegg.inference.metric.grasps.predict_metric`), so the scale the
   network sees stays its training scale at every cycle while the camera descends;
2. ``network``: the tiles through the :class:`~pegg.inference.GraspPredictor` (or a simulated
   network's ``metric`` method, e.g. :class:`pegg.sim.oracle.OraclePredictor`);
3. ``postprocess``: the tiles' grasps merged in metres, each candidate passing the candidate
   checks of the metric path (the jaw clearance check,
   :func:`pegg.inference.metric.jaws.check_jaws`,
   and whatever else :func:`~pegg.inference.metric.grasps.predict_metric` checks: this is the one
   call point, so a check added there applies to the loop too); ``track``:
   :class:`~pegg.control.tracking.MetricTracker` keeps, of the ``k`` best, the one nearest in
   metres (world frame) to the current target, within its gate (a farther one is taken only
   after a few frames without a near one);

``crop`` (the paper's protocol):

1. ``input``: the camera image's centred square (the largest) is resized to the network input
   and normalised (:func:`pegg.inference.prepare_input`: ``pegg.data.dataset.resize_square``,
   Jacquard's rule, and ``pegg.data.normalise.make_input``), exactly as for training;
2. ``network``: the raw maps ``(quality, cos, sin, opening)`` from a
   :class:`pegg.inference.GraspPredictor` (eager torch, ONNX Runtime or OpenVINO; fp32 or bf16)
   or from a simulated network;
3. ``postprocess``: :func:`pegg.encoding.postprocess` (only in the tracker's window, grown
   by the peak spacing, once a grasp is tracked and the tracker has a ``window``:
   :func:`pegg.encoding.postprocess_region`), then ``track``: :class:`GraspTracker` picks the
   grasp (in the whole frame when the window has none), mapped back to camera pixels with
   :mod:`pegg.geometry`;

and then, in both:

4. ``control``: the grasp goes into the world (:func:`image_grasp_to_world`), the pre-grasp pose
   ``approach_m`` before it along the approach axis is the PBVS target, and
   :class:`PBVSController` gives the world-frame velocity ``(v, omega)``. Once the end
   effector is within ``commit_m`` of the pre-grasp pose the target is committed: detections
   within ``reset_m`` of it no longer move it (their frame-to-frame jitter would keep PBVS from
   ever settling within its tolerances), a detection farther away (the object was moved, or
   another grasp won) replaces it and the approach goes on.

The network is a :class:`~pegg.inference.GraspPredictor` (any checkpoint, module or exported
model, on any backend); the simulator's :class:`pegg.sim.oracle.OraclePredictor` plays a perfect
network through the :data:`Predictor` interface. The controller needs numpy, torch and the
inference path only (no pybullet), so a real robot can run it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from pegg.camera import PinholeCamera
from pegg.control.options import PIPELINES
from pegg.control.pbvs import PBVSController
from pegg.control.tracking import GraspTracker, MetricTracker, grasp_row
from pegg.control.transforms import (
    WorldGrasp,
    axis_angle_to_matrix,
    camera_to_world,
    grasp_to_world,
    image_grasp_to_world,
    make_pose,
    matrix_to_axis_angle,
    nearest_grasp_rotation,
    table_plane,
    world_to_pixel,
    yaw_of,
)
from pegg.data.normalise import check_modality
from pegg.encoding import postprocess, postprocess_region
from pegg.geometry import Grasps
from pegg.inference import GraspPredictor, InputCrop, prepare_input
from pegg.inference.metric.jaws import JawCheck
from pegg.inference.metric.plane import Plane
from pegg.inference.result import Prediction

__all__ = [
    "PIPELINES",
    "STAGES",
    "ClosedLoopGrasper",
    "Command",
    "InputCrop",
    "MetricNetwork",
    "Observation",
    "Predictor",
]

STAGES = ("input", "network", "postprocess", "track", "control")
"""The timed stages of one :meth:`ClosedLoopGrasper.step` (see the module docstring)."""
_METRIC_INPUT = ("plane", "resample", "tiles")  # the metric path's stages of this "input"


@dataclass
class Observation:
    """One camera frame: ``rgb`` ``(H, W, 3)`` uint8 (or ``None``), ``depth`` ``(H, W)`` z-depth
    metres (holes ``<= 0``), the poses ``T_world_camera`` and ``T_world_ee`` ``4x4`` and, in
    simulation, ``segmentation`` ``(H, W)`` int (0 background, ``k > 0`` objects) and
    ``true_depth``, the noise-free depth when ``depth`` is a simulated sensor's (metres)."""

    rgb: np.ndarray | None
    depth: np.ndarray
    T_world_camera: np.ndarray
    T_world_ee: np.ndarray
    segmentation: np.ndarray | None = None
    true_depth: np.ndarray | None = None


Predictor = Callable[[torch.Tensor, Observation, InputCrop], Sequence[torch.Tensor]]
"""A simulated network: ``predict(x (1, C, S, S), observation, crop) -> (quality, cos, sin,
opening)``, each ``(1, 1, S, S)``, the raw maps of the input ``x`` (which ``observation`` and
``crop`` produced). For ``pipeline="metric"`` it also has a :data:`MetricNetwork` method
``metric``."""

MetricNetwork = Callable[
    [Observation, PinholeCamera, "Plane | None", int, "tuple[int, int, int, int] | None"],
    Prediction,
]
"""A simulated network on the metric path: ``metric(observation, intrinsics, plane, k, roi)``
-> the best ``k`` checked grasps centred in the ``roi`` ``(x, y, w, h)`` (``None``: the frame),
:func:`pegg.inference.metric.grasps.predict_metric`'s result."""


@dataclass
class Command:
    """One control cycle's output.

    ``velocity`` ``(6,)``: world-frame ``(v m/s, omega rad/s)`` (zero without a target);
    ``target``: the tracked world grasp (``None`` before any); ``pregrasp``: the PBVS target pose
    ``T_world_ee`` ``4x4``; ``done``: the pre-grasp pose is reached; ``lost``: this frame had no
    usable grasp (the previous target is kept); ``grasp``: the tracked grasp in camera pixels
    (``None`` when lost); ``timings``: seconds spent in each of :data:`STAGES`; ``track_m``
    (metric pipeline): the distance in metres from the current target to the nearest candidate
    (the one chosen, or one refused beyond the tracker's gate; ``nan`` on a first frame,
    without candidates, and in the crop pipeline).
    """

    velocity: np.ndarray
    target: WorldGrasp | None
    pregrasp: np.ndarray | None
    done: bool
    lost: bool
    grasp: Grasps | None
    timings: dict[str, float] = field(default_factory=dict)
    track_m: float = math.nan


class ClosedLoopGrasper:
    """Closed-loop grasp detection, tracking and PBVS (module docstring).

    Args:
        predictor: a :class:`~pegg.inference.GraspPredictor`, a grasp network or
            ``GraspModule`` (run by a torch ``GraspPredictor``), or a simulated
            :data:`Predictor`.
        modality: network input, ``d``, ``rgb`` or ``rgbd`` (default: the predictor's; needed
            for a :data:`Predictor`).
        input_size: side of the square network input in pixels (as ``modality``).
        intrinsics: the camera's intrinsics (pixels of the full camera image; required).
        tracker: grasp tracker: a :class:`MetricTracker` for ``pipeline="metric"`` (default
            ``MetricTracker()``: the 5 best, nearest in metres), a :class:`GraspTracker` for
            ``"crop"`` (default ``GraspTracker()``: top 5, 8 px, threshold 0.2).
        controller: PBVS controller (default ``PBVSController()``).
        approach_m: distance (metres) of the pre-grasp pose before the grasp point along the
            approach axis (the end effector's ``z``); the final approach is left to the caller.
        depth_window: radius (pixels) of the median depth window at the grasp centre (crop
            pipeline; the metric path takes the median of its own 5 x 5 window).
        smoothing: weight of the previous target in an exponential filter of the world target
            (position, orientation and opening; 0 = none), which damps the frame-to-frame jitter
            of the detections; a new grasp farther than ``reset_m`` from the filtered one
            replaces it outright.
        reset_m: distance (metres) beyond which a new grasp is not filtered with the old one.
        commit_m: distance (metres) of the end effector from the pre-grasp pose under which
            the target is committed (module docstring); ``0`` never commits.
        pipeline: ``metric`` (default) or ``crop`` (:data:`PIPELINES`, module docstring).
        table_z: world height (metres) of the table plane, the working plane of the metric
            pipeline (from the camera pose each cycle); ``None`` fits it to each frame's depth.
        jaws: the metric pipeline's jaw clearance check (``True``: the default
            :class:`~pegg.inference.metric.jaws.JawCheck`, or one of other settings, or ``False``).
        checks: the metric pipeline's executability checks (:mod:`pegg.executability`) for a
            network; off by default in the loop, where the closed-loop table was measured
            without them (docs/closed_loop.md).
        rescue: with the checks off, a frame none of whose candidates passes the jaw check is
            searched again on the same maps with the checks' turns, fill and slides
            (``predict_metric``'s ``rescue``), instead of counting as a frame without a grasp
            (default on; docs/closed_loop.md has the measurement).
        window_m: once a target is tracked, the metric pipeline searches only the square of
            half-side ``window_m`` metres (at the target's depth) around it in the image, one
            tile instead of the frame's; a frame whose window has no grasp is searched whole
            in the same cycle. ``None``: always the whole frame.
        avoid_m: after an attempt reported missed (:meth:`note_outcome`), the metric
            pipeline passes over candidates within ``avoid_m`` metres (world frame) of that
            attempt's target while any other candidate is left, so a grasp that just failed
            on an unmoved object is not retried unchanged; a lift forgets the misses (the
            scene has changed). ``0`` (the default): retry unchanged; 0.03 m measured no
            better in the oracle's clutter scenes (docs/closed_loop.md).
    """

    def __init__(
        self,
        predictor: GraspPredictor | Predictor | nn.Module,
        modality: str | None = None,
        input_size: int | None = None,
        intrinsics: PinholeCamera | None = None,
        tracker: GraspTracker | MetricTracker | None = None,
        controller: PBVSController | None = None,
        approach_m: float = 0.2,
        depth_window: int = 2,
        smoothing: float = 0.5,
        reset_m: float = 0.03,
        commit_m: float = 0.03,
        pipeline: str = "metric",
        table_z: float | None = 0.0,
        jaws: bool | JawCheck = True,
        checks: bool = False,
        rescue: bool = True,
        window_m: float | None = 0.1,
        avoid_m: float = 0.0,
    ) -> None:
        if pipeline not in PIPELINES:
            raise ValueError(
                f"ClosedLoopGrasper: pipeline must be one of {', '.join(PIPELINES)}; "
                f"got {pipeline!r}"
            )
        if not 0 <= smoothing < 1:
            raise ValueError(f"ClosedLoopGrasper: smoothing must be in [0, 1); got {smoothing}")
        if not commit_m >= 0:
            raise ValueError(f"ClosedLoopGrasper: commit_m must be >= 0; got {commit_m}")
        if intrinsics is None:
            raise ValueError("ClosedLoopGrasper: give the camera's intrinsics=")
        if isinstance(predictor, nn.Module):
            predictor = GraspPredictor(predictor, modality=modality, input_size=input_size)
        if isinstance(predictor, GraspPredictor):
            for name, value in (("modality", modality), ("input_size", input_size)):
                if value is not None and value != getattr(predictor, name):
                    raise ValueError(
                        f"ClosedLoopGrasper: {name}={value!r} but the network takes "
                        f"{getattr(predictor, name)!r}"
                    )
            modality, input_size = predictor.modality, predictor.input_size
            if pipeline == "metric" and predictor.scale is None:
                raise ValueError(
                    f"ClosedLoopGrasper: {predictor.source} records no training scale; "
                    "pipeline='metric' needs one (GraspPredictor(..., scale=M_PER_PX)), or "
                    "use pipeline='crop'"
                )
        elif pipeline == "metric":
            if not callable(getattr(predictor, "metric", None)):
                raise ValueError(
                    "ClosedLoopGrasper: a simulated predictor on pipeline='metric' needs a "
                    "metric(observation, intrinsics, plane, k, roi) method; or use pipeline='crop'"
                )
            modality = modality or getattr(predictor, "modality", None)
            input_size = input_size or getattr(predictor, "input_size", None)
        if modality is None or input_size is None:
            raise ValueError(
                "ClosedLoopGrasper: a simulated predictor needs modality= and input_size="
            )
        self.predictor = predictor
        self.modality = check_modality(modality)
        self.input_size = int(input_size)
        self.intrinsics: PinholeCamera = intrinsics
        self.pipeline = pipeline
        wanted = MetricTracker if pipeline == "metric" else GraspTracker
        if tracker is not None and not isinstance(tracker, wanted):
            raise ValueError(
                f"ClosedLoopGrasper: pipeline={pipeline!r} tracks with a {wanted.__name__}; "
                f"got a {type(tracker).__name__}"
            )
        self.tracker: GraspTracker | MetricTracker = tracker or wanted()
        self.table_z = None if table_z is None else float(table_z)
        self.jaws = jaws
        self.checks = bool(checks)
        self.rescue = bool(rescue)
        if window_m is not None and not window_m > 0:
            raise ValueError(f"ClosedLoopGrasper: window_m must be > 0 or None; got {window_m}")
        self.window_m = None if window_m is None else float(window_m)
        if not avoid_m >= 0:
            raise ValueError(f"ClosedLoopGrasper: avoid_m must be >= 0; got {avoid_m}")
        self.avoid_m = float(avoid_m)
        #: World positions (metres) of the targets of missed attempts since the last lift.
        self.missed_m: list[np.ndarray] = []
        self.controller = controller or PBVSController()
        self.approach_m = float(approach_m)
        self.depth_window = int(depth_window)
        self.smoothing = float(smoothing)
        self.reset_m = float(reset_m)
        self.commit_m = float(commit_m)
        self.target: WorldGrasp | None = None
        self.committed = False

    @classmethod
    def from_checkpoint(
        cls,
        source: str | Path,
        intrinsics: PinholeCamera,
        device: str = "cpu",
        backend: str | None = None,
        precision: str | None = None,
        threads: int | None = None,
        **kwargs,
    ) -> ClosedLoopGrasper:
        """A grasper running a trained ``GraspModule`` checkpoint or an exported model at its
        modality and input size, on ``backend`` in ``precision`` (``GraspPredictor``'s
        arguments); ``kwargs`` go to the constructor."""
        predictor = GraspPredictor(
            source, backend=backend, precision=precision, device=device, threads=threads
        )
        return cls(predictor, intrinsics=intrinsics, **kwargs)

    def reset(self) -> None:
        """Start a new attempt: forget the tracked grasp and target (the misses are kept)."""
        self.tracker.reset()
        self.target = None
        self.committed = False

    def note_outcome(self, lifted: bool) -> None:
        """Report how the attempt on the current target ended (call it before :meth:`reset`):
        a miss keeps the target's position, so that the next attempts of the metric pipeline
        try another grasp first (``avoid_m``); a lift forgets every miss."""
        if lifted:
            self.missed_m.clear()
        elif self.target is not None:
            self.missed_m.append(np.asarray(self.target.position, dtype=np.float64).copy())

    def _untried(self, positions: np.ndarray) -> np.ndarray:
        """The indices of the candidates (world positions ``(N, 3)``, best first) farther than
        ``avoid_m`` from every missed target; all of them when none is (nothing else to try)."""
        everything = np.arange(len(positions))
        if not self.missed_m or self.avoid_m <= 0 or not len(positions):
            return everything
        missed = np.stack(self.missed_m)
        gaps = np.linalg.norm(positions[:, None, :] - missed[None, :, :], axis=2).min(axis=1)
        kept = everything[gaps > self.avoid_m]
        return kept if len(kept) else everything

    def pregrasp_pose(self, target: WorldGrasp) -> np.ndarray:
        """``T_world_ee`` of the pre-grasp: the grasp frame moved back ``approach_m`` along its
        approach axis."""
        return make_pose(target.rotation, target.position - self.approach_m * target.rotation[:, 2])

    def _filtered(self, seen: WorldGrasp, T_world_ee: np.ndarray) -> WorldGrasp:
        """The new target from grasp ``seen``: blended with the current target (see
        ``smoothing``; of ``seen`` and its symmetric twin, the one nearer the current target),
        then turned to the twin nearer the end effector, so PBVS never turns more than 90
        degrees about the approach axis."""
        old = self.target
        if old is not None and np.linalg.norm(seen.position - old.position) <= self.reset_m:
            keep = self.smoothing
            near = nearest_grasp_rotation(seen.rotation, old.rotation)
            turn = matrix_to_axis_angle(near @ old.rotation.T)
            seen = dataclasses.replace(
                seen,
                position=keep * old.position + (1 - keep) * seen.position,
                rotation=axis_angle_to_matrix((1 - keep) * turn) @ old.rotation,
                opening_m=keep * old.opening_m + (1 - keep) * seen.opening_m,
                jaw_m=keep * old.jaw_m + (1 - keep) * seen.jaw_m,
            )
        rotation = nearest_grasp_rotation(seen.rotation, T_world_ee[:3, :3])
        return dataclasses.replace(seen, rotation=rotation, yaw=yaw_of(rotation))

    def _holds(self, seen: WorldGrasp) -> bool:
        """Whether a committed target stays as it is for grasp ``seen`` (within ``reset_m``)."""
        return (
            self.committed
            and self.target is not None
            and bool(np.linalg.norm(seen.position - self.target.position) <= self.reset_m)
        )

    def _reference(self, T_world_camera: np.ndarray, crop: InputCrop) -> tuple[float, float] | None:
        """The current target's position in this frame's network-input pixels (or ``None``)."""
        if self.target is None:
            return None
        pixel, z = world_to_pixel(self.target.position, self.intrinsics, T_world_camera)
        if not z > 0:
            return None
        return crop.point_to_input(float(pixel[0]), float(pixel[1]))

    def plane(self, T_world_camera: np.ndarray) -> Plane | None:
        """The metric pipeline's working plane in the camera frame: the table ``z = table_z``
        seen from the camera pose; ``None`` (fit it to the depth) without ``table_z``."""
        if self.table_z is None:
            return None
        return table_plane(T_world_camera, self.table_z)

    def step(
        self,
        rgb: np.ndarray | None,
        depth: np.ndarray,
        T_world_camera: np.ndarray,
        T_world_ee: np.ndarray,
        segmentation: np.ndarray | None = None,
        true_depth: np.ndarray | None = None,
    ) -> Command:
        """One control cycle on a camera frame (see :class:`Observation` for the arguments;
        ``segmentation`` and ``true_depth`` exist in simulation only, for the oracle)."""
        observation = Observation(rgb, depth, T_world_camera, T_world_ee, segmentation, true_depth)
        if self.pipeline == "metric":
            grasp, seen, spans, track_m = self._see_metric(observation)
        else:
            grasp, seen, spans = self._see_crop(observation)
            track_m = math.nan
        t3 = time.perf_counter()
        if seen is not None and not self._holds(seen):
            self.target = self._filtered(seen, T_world_ee)
            self.committed = False
        pregrasp = None if self.target is None else self.pregrasp_pose(self.target)
        if pregrasp is None:
            velocity, done = np.zeros(6), False
        else:
            velocity = self.controller.command(T_world_ee, pregrasp)
            done = self.controller.reached(T_world_ee, pregrasp)
            near = np.linalg.norm(pregrasp[:3, 3] - np.asarray(T_world_ee)[:3, 3])
            self.committed |= bool(self.commit_m > 0 and near <= self.commit_m)
        t4 = time.perf_counter()
        timings = dict(zip(STAGES, (*spans, t4 - t3), strict=True))
        return Command(
            velocity, self.target, pregrasp, done, grasp is None, grasp, timings, track_m
        )

    def _see_metric(
        self, observation: Observation
    ) -> tuple[Grasps | None, WorldGrasp | None, tuple[float, ...], float]:
        """The metric pipeline's grasp of a frame (camera pixels), its world grasp, the seconds
        of the input, network, postprocess and track stages, and the tracking distance (m)."""
        T_world_camera = observation.T_world_camera
        plane = self.plane(T_world_camera)
        window = self._window(T_world_camera)
        prediction = self._predict_metric(observation, plane, window)
        stages = dict(prediction.timings)
        if window is not None and not len(prediction.grasps):  # nothing in the window
            prediction = self._predict_metric(observation, plane, None)
            for name, seconds in prediction.timings.items():
                stages[name] = stages.get(name, 0.0) + seconds
        t0 = time.perf_counter()
        spans = (
            sum(stages.get(name, 0.0) for name in _METRIC_INPUT),
            stages.get("network", 0.0),
            stages.get("merge", 0.0),
        )
        positions = camera_to_world(prediction.centres_m, T_world_camera).reshape(-1, 3)
        reference = None if self.target is None else self.target.position
        assert isinstance(self.tracker, MetricTracker)
        untried = self._untried(positions)
        index, track_m = self.tracker.update(positions[untried], reference)
        if index < 0:
            return None, None, (*spans, time.perf_counter() - t0), track_m
        index = int(untried[index])
        found = prediction.grasps
        quality = math.nan if found.quality is None else float(found.quality[index])
        seen = grasp_to_world(
            prediction.centres_m[index],
            float(found.angles[index]),
            float(prediction.openings_m[index]),
            float(prediction.jaws_m[index]),
            quality,
            (float(found.centres[index, 0]), float(found.centres[index, 1])),
            T_world_camera,
        )
        return grasp_row(found, index), seen, (*spans, time.perf_counter() - t0), track_m

    def _predict_metric(
        self,
        observation: Observation,
        plane: Plane | None,
        roi: tuple[int, int, int, int] | None,
    ) -> Prediction:
        """The metric path on one frame (module docstring): the candidate checks run inside
        :func:`~pegg.inference.metric.grasps.predict_metric`, for networks and simulated ones
        alike."""
        k = self.tracker.k
        if isinstance(self.predictor, GraspPredictor):
            return self.predictor.predict_metric(
                observation.rgb,
                observation.depth,
                self.intrinsics,
                k,
                roi=roi,
                jaws=self.jaws,
                plane=plane,
                checks=self.checks,
                rescue=self.rescue and not self.checks,
            )
        metric: MetricNetwork = getattr(self.predictor, "metric")  # noqa: B009 (a protocol)
        return metric(observation, self.intrinsics, plane, k, roi)

    def _window(self, T_world_camera: np.ndarray) -> tuple[int, int, int, int] | None:
        """The metric pipeline's search window ``(x, y, w, h)`` (pixels) around the current
        target's image (``window_m``), clipped to the frame; ``None`` for the whole frame (no
        target or window, or a window mostly outside the frame)."""
        if self.window_m is None or self.target is None:
            return None
        pixel, z = world_to_pixel(self.target.position, self.intrinsics, T_world_camera)
        if not z > 0:
            return None
        half = self.window_m * self.intrinsics.fx / float(z)
        row, col = float(pixel[0]), float(pixel[1])
        height, width = self.intrinsics.height, self.intrinsics.width
        top, left = max(int(row - half), 0), max(int(col - half), 0)
        bottom, right = min(int(row + half) + 1, height), min(int(col + half) + 1, width)
        if bottom - top < half or right - left < half:
            return None
        return (left, top, right - left, bottom - top)

    def _see_crop(
        self, observation: Observation
    ) -> tuple[Grasps | None, WorldGrasp | None, tuple[float, ...]]:
        """The crop pipeline's grasp of a frame (camera pixels), its world grasp and the
        seconds of the input, network, postprocess and track stages."""
        rgb, depth, T_world_camera = observation.rgb, observation.depth, observation.T_world_camera
        t0 = time.perf_counter()
        holes = self.predictor.holes if isinstance(self.predictor, GraspPredictor) else "fill"
        x, crop = prepare_input(rgb, depth, self.modality, self.input_size, holes)
        t1 = time.perf_counter()
        if isinstance(self.predictor, GraspPredictor):
            maps: Sequence[torch.Tensor] = self.predictor.maps(x)
        else:
            maps = self.predictor(x, observation, crop)
        t2 = time.perf_counter()
        reference = self._reference(T_world_camera, crop)
        height, width = maps[0].shape[-2:]
        assert isinstance(self.tracker, GraspTracker)
        region = self.tracker.region((int(height), int(width)), reference)
        if region is not None:
            q_raw, cos_raw, sin_raw, opening_raw = maps
            quality, angle, opening_px = postprocess_region(
                q_raw, cos_raw, sin_raw, opening_raw, *region
            )
            t_post = time.perf_counter()
            origin = (region[0][0], region[1][0])
            track = self.tracker.update(quality[0], angle[0], opening_px[0], reference, origin)
        if region is None or track.lost:
            quality, angle, opening_px = postprocess(*maps)
            t_post = time.perf_counter()
            track = self.tracker.update(quality[0], angle[0], opening_px[0], reference)
        grasp = None if track.lost or track.grasp is None else crop.grasps_to_camera(track.grasp)
        seen = None
        if grasp is not None:
            seen = image_grasp_to_world(
                grasp, depth, self.intrinsics, T_world_camera, self.depth_window
            )
            if seen is None:
                grasp = None
        t3 = time.perf_counter()
        return grasp, seen, (t1 - t0, t2 - t1, t_post - t2, t3 - t_post)
