"""Closed-loop grasping (the paper's robot control system, ``docs/protocol.md`` section 12): rigid
transforms and image grasps in the world, grasp tracking, position-based visual servoing and the
per-cycle grasper that ties them to a grasp network.

Imports numpy, torch and the inference path only (no pybullet, no simulator), so a real robot
can use it; the camera model is :class:`pegg.camera.PinholeCamera`.
"""

from pegg.control.grasper import (
    ClosedLoopGrasper,
    Command,
    InputCrop,
    Observation,
)
from pegg.control.pbvs import PBVSController, integrate_pose
from pegg.control.tracking import GraspTracker, TrackResult
from pegg.control.transforms import (
    WorldGrasp,
    camera_to_world,
    image_grasp_to_world,
    pose_error,
)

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
