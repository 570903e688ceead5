"""Closed-loop grasping (the paper's robot control system, ``docs/protocol.md`` section 12): rigid
transforms and image grasps in the world, grasp tracking, position-based visual servoing and the
per-cycle grasper that ties them to a grasp network.

Imports numpy, torch and the inference path only (no pybullet, no simulator), so a real robot
can use it; the camera model is :class:`pegg.camera.PinholeCamera`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.control.grasper import ClosedLoopGrasper, Command, InputCrop, Observation
    from pegg.control.pbvs import PBVSController, integrate_pose
    from pegg.control.tracking import GraspTracker, TrackResult
    from pegg.control.transforms import (
        WorldGrasp,
        camera_to_world,
        image_grasp_to_world,
        pose_error,
    )

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "ClosedLoopGrasper": "pegg.control.grasper",
    "Command": "pegg.control.grasper",
    "GraspTracker": "pegg.control.tracking",
    "InputCrop": "pegg.control.grasper",
    "Observation": "pegg.control.grasper",
    "PBVSController": "pegg.control.pbvs",
    "TrackResult": "pegg.control.tracking",
    "WorldGrasp": "pegg.control.transforms",
    "camera_to_world": "pegg.control.transforms",
    "image_grasp_to_world": "pegg.control.transforms",
    "integrate_pose": "pegg.control.pbvs",
    "pose_error": "pegg.control.transforms",
}

__all__ = [
    "ClosedLoopGrasper",
    "Command",
    "GraspTracker",
    "InputCrop",
    "Observation",
    "PBVSController",
    "TrackResult",
    "WorldGrasp",
    "camera_to_world",
    "image_grasp_to_world",
    "integrate_pose",
    "pose_error",
]

__getattr__ = lazy_exports(__name__, _EXPORTS)
