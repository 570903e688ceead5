"""From ROS messages to grasp poses without ROS: ``sensor_msgs/Image`` (or
``CompressedImage``) colour and depth plus ``CameraInfo`` in; ``PoseStamped``-shaped grasp
poses in the camera's optical frame and a picture of the grasps out.

:class:`GraspAdapter` reads messages by their fields (``rosbags``' message classes and
``rclpy``'s alike: :mod:`pegg.sources.messages`), so it is what the ROS 2 node
(:mod:`pegg.ros.node`) runs and what the tests drive with ``rosbags`` messages. Depth must be
registered to the colour image (a RealSense driver's ``aligned_depth_to_color``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pegg.detection import THRESHOLD, TOP_K
from pegg.inference.errors import InputError
from pegg.inference.files.frames import image_camera
from pegg.inference.files.intrinsics import Intrinsics, intrinsics_from_message
from pegg.inference.files.pictures import prediction_picture
from pegg.inference.files.predictions import DETECT_MANY
from pegg.inference.files.records import MaxOpening, keep_fitting
from pegg.inference.metric.jaws import JawCheck
from pegg.inference.predictor import GraspPredictor
from pegg.outputs import APPROACHES, grasp_poses, pose_messages
from pegg.sources.messages import colour_rgb, depth_metres, stamp_ns

__all__ = ["AdapterResult", "GraspAdapter"]


@dataclass
class AdapterResult:
    """One frame's grasps, best first: ``records`` (:mod:`pegg.inference.files.records`),
    ``poses`` ``(N, 4, 4)`` ``T_camera_grasp`` (:mod:`pegg.outputs`), ``messages`` (the same as
    ``PoseStamped``-shaped dicts), ``picture`` ``(H', W', 3)`` uint8 RGB (the grasps drawn on
    the colour image, with a legend), ``frame_id`` and ``stamp_ns`` (the colour image's)."""

    records: list[dict[str, Any]]
    poses: np.ndarray
    messages: list[dict[str, Any]]
    picture: np.ndarray
    frame_id: str
    stamp_ns: int


class GraspAdapter:
    """Grasp poses of ROS image messages with ``predictor`` (module docstring).

    ``top_k`` grasps within ``max_opening``; ``jaw_check``: the depth's clearance check
    (:mod:`pegg.inference.metric.jaws`); ``checks``: the executability checks
    (:mod:`pegg.executability`); ``approach``: ``camera`` (the optical axis) or ``normal`` (the
    fitted table's); ``depth_scale``: metres per unit of integer depth (default ROS's
    millimetre); ``frame_id``: the poses' frame (default the colour image's ``frame_id``).
    Call :meth:`camera_info` with a ``CameraInfo`` before :meth:`process`."""

    def __init__(
        self,
        predictor: GraspPredictor,
        top_k: int = TOP_K,
        max_opening: MaxOpening | None = None,
        jaw_check: bool = True,
        checks: bool = True,
        approach: str = "camera",
        depth_scale: float | None = None,
        frame_id: str | None = None,
    ) -> None:
        if approach not in APPROACHES:
            raise InputError(f"approach {approach!r}: expected one of {', '.join(APPROACHES)}")
        if predictor.scale is None:
            raise InputError(
                f"{predictor.source}: records no training scale (metres per input pixel); "
                "give GraspPredictor(..., scale=M_PER_PX)"
            )
        self.predictor, self.top_k, self.max_opening = predictor, int(top_k), max_opening
        self.approach, self.depth_scale, self.frame_id = approach, depth_scale, frame_id
        self.jaws: bool | JawCheck = jaw_check
        self.checks = bool(checks)
        if jaw_check and max_opening is not None and max_opening.metric:
            self.jaws = JawCheck(max_opening_m=max_opening.value)
        self.intrinsics: Intrinsics | None = None

    @classmethod
    def from_model(
        cls,
        model: str | Path,
        top_k: int = TOP_K,
        max_opening: MaxOpening | None = None,
        backend: str | None = None,
        threads: int | None = None,
        threshold: float = THRESHOLD,
        **kw: Any,
    ) -> GraspAdapter:
        """The adapter of a checkpoint, export or ``pretrained:NAME`` ``model``."""
        predictor = GraspPredictor(
            model,
            backend=backend,
            threads=threads,
            k=top_k,
            threshold=threshold,
        )
        return cls(predictor, top_k, max_opening, **kw)

    def camera_info(self, message: Any) -> None:
        """Take the camera's intrinsics from a ``CameraInfo`` message."""
        self.intrinsics = intrinsics_from_message(message, "camera_info")

    def process(self, colour: Any, depth: Any) -> AdapterResult:
        """The grasps of one colour and registered depth message."""
        if self.intrinsics is None:
            raise InputError("camera_info: no CameraInfo received yet; call camera_info() first")
        rgb = colour_rgb(colour, "colour image")
        metres = depth_metres(depth, self.depth_scale, "depth image")
        if metres.shape != rgb.shape[:2]:
            raise InputError(
                f"depth image is {metres.shape[1]}x{metres.shape[0]} but the colour image is "
                f"{rgb.shape[1]}x{rgb.shape[0]}; subscribe to the depth aligned to colour"
            )
        camera = image_camera(self.intrinsics, rgb.shape, Path("colour image"))
        k = DETECT_MANY if self.max_opening is not None else self.top_k  # room to skip wide ones
        result = self.predictor.predict(
            rgb,
            metres,
            k=k,
            intrinsics=camera,
            jaws=self.jaws,
            checks=self.checks,
            colour_order="rgb",  # colour_rgb converted it from the message's encoding
        )
        records = keep_fitting(result.records(), self.max_opening, self.top_k)
        normal = np.asarray(result.plane.normal) if self.approach == "normal" else None
        poses = grasp_poses(records, camera, normal)
        frame_id = self.frame_id or str(colour.header.frame_id)
        stamp = stamp_ns(colour)
        legend = [
            f"{len(records)} grasp(s)",
            f"table {result.plane.distance_m:.3f} m away",
        ]
        picture = prediction_picture(rgb, records, result.tiling.frame_boxes(), None, None, legend)
        messages = pose_messages(records, poses, frame_id, stamp)
        return AdapterResult(records, poses, messages, picture, frame_id, stamp)
