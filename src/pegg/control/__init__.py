"""Closed-loop grasping (the paper's robot control system, ``shared/PROTOCOL.md`` §9): camera
model and transforms, grasp tracking, position-based visual servoing and the per-cycle grasper
that ties them to a grasp network (or a simulated oracle)."""

from pegg.control.grasper import (
    ClosedLoopGrasper,
    Command,
    InputCrop,
    NetworkPredictor,
    Observation,
    OraclePredictor,
)
from pegg.control.pbvs import PBVSController, integrate_pose
from pegg.control.tracking import GraspTracker, TrackResult
from pegg.control.transforms import (
    CameraIntrinsics,
    WorldGrasp,
    camera_to_world,
    image_grasp_to_world,
    pixel_to_camera,
    pose_error,
)

__all__ = [
    "CameraIntrinsics",
    "ClosedLoopGrasper",
    "Command",
    "GraspTracker",
    "InputCrop",
    "NetworkPredictor",
    "Observation",
    "OraclePredictor",
    "PBVSController",
    "TrackResult",
    "WorldGrasp",
    "camera_to_world",
    "image_grasp_to_world",
    "integrate_pose",
    "pixel_to_camera",
    "pose_error",
]
