"""The closed-loop grasp controller: camera images in, a velocity command out, every cycle.

One :meth:`ClosedLoopGrasper.step`:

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
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from pegg.camera import PinholeCamera
from pegg.control.pbvs import PBVSController
from pegg.control.tracking import GraspTracker
from pegg.control.transforms import (
    WorldGrasp,
    axis_angle_to_matrix,
    image_grasp_to_world,
    make_pose,
    matrix_to_axis_angle,
    nearest_grasp_rotation,
    world_to_pixel,
    yaw_of,
)
from pegg.data.normalise import check_modality
from pegg.encoding import postprocess, postprocess_region
from pegg.geometry import Grasps
from pegg.inference import GraspPredictor, InputCrop, prepare_input

__all__ = [
    "STAGES",
    "ClosedLoopGrasper",
    "Command",
    "InputCrop",
    "Observation",
    "Predictor",
]

STAGES = ("input", "network", "postprocess", "track", "control")
"""The timed stages of one :meth:`ClosedLoopGrasper.step` (see the module docstring)."""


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
``crop`` produced)."""


@dataclass
class Command:
    """One control cycle's output.

    ``velocity`` ``(6,)``: world-frame ``(v m/s, omega rad/s)`` (zero without a target);
    ``target``: the tracked world grasp (``None`` before any); ``pregrasp``: the PBVS target pose
    ``T_world_ee`` ``4x4``; ``done``: the pre-grasp pose is reached; ``lost``: this frame had no
    usable grasp (the previous target is kept); ``grasp``: the tracked grasp in camera pixels
    (``None`` when lost); ``timings``: seconds spent in each of :data:`STAGES`.
    """

    velocity: np.ndarray
    target: WorldGrasp | None
    pregrasp: np.ndarray | None
    done: bool
    lost: bool
    grasp: Grasps | None
    timings: dict[str, float] = field(default_factory=dict)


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
        tracker: grasp tracker (default ``GraspTracker()``: top 5, 8 px, threshold 0.2).
        controller: PBVS controller (default ``PBVSController()``).
        approach_m: distance (metres) of the pre-grasp pose before the grasp point along the
            approach axis (the end effector's ``z``); the final approach is left to the caller.
        depth_window: radius (pixels) of the median depth window at the grasp centre.
        smoothing: weight of the previous target in an exponential filter of the world target
            (position, orientation and opening; 0 = none), which damps the frame-to-frame jitter
            of the detections; a new grasp farther than ``reset_m`` from the filtered one
            replaces it outright.
        reset_m: distance (metres) beyond which a new grasp is not filtered with the old one.
        commit_m: distance (metres) of the end effector from the pre-grasp pose under which
            the target is committed (module docstring); ``0`` never commits.
    """

    def __init__(
        self,
        predictor: GraspPredictor | Predictor | nn.Module,
        modality: str | None = None,
        input_size: int | None = None,
        intrinsics: PinholeCamera | None = None,
        tracker: GraspTracker | None = None,
        controller: PBVSController | None = None,
        approach_m: float = 0.2,
        depth_window: int = 2,
        smoothing: float = 0.5,
        reset_m: float = 0.03,
        commit_m: float = 0.03,
    ) -> None:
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
        if modality is None or input_size is None:
            raise ValueError(
                "ClosedLoopGrasper: a simulated predictor needs modality= and input_size="
            )
        self.predictor = predictor
        self.modality = check_modality(modality)
        self.input_size = int(input_size)
        self.intrinsics: PinholeCamera = intrinsics
        self.tracker = tracker or GraspTracker()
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
        """Start a new attempt: forget the tracked grasp and target."""
        self.tracker.reset()
        self.target = None
        self.committed = False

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
        t3 = time.perf_counter()
        if grasp is not None:
            seen = image_grasp_to_world(
                grasp, depth, self.intrinsics, T_world_camera, self.depth_window
            )
            if seen is None:
                grasp = None
            elif not self._holds(seen):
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
        spans = (t1 - t0, t2 - t1, t_post - t2, t3 - t_post, t4 - t3)
        timings = dict(zip(STAGES, spans, strict=True))
        return Command(velocity, self.target, pregrasp, done, grasp is None, grasp, timings)
