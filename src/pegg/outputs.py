"""Grasps as other tools read them: 6-DoF poses in the camera frame, graspnetAPI's
``GraspGroup`` array and ROS ``geometry_msgs/PoseStamped``-shaped dicts.

A grasp record (:mod:`pegg.inference.files.records`: centre ``row, col``, angle, opening and
the camera-frame centre ``x_m, y_m, z_m`` from the depth at the centre) becomes the pose
``T_camera_grasp`` of the grasp frame of :mod:`pegg.control.transforms`: origin at the
surface point seen at the centre, ``z`` the approach direction (into the scene: the camera's
optical axis, or the fitted table's normal away from the camera), ``x`` the closing axis
(the image direction ``(cos theta, -sin theta)`` of ``docs/protocol.md`` section 1 at the
centre's depth, made orthogonal to the approach), ``y = z x x``. :func:`to_frame` moves
poses into another frame (a robot's base) with a ``4x4`` transform.

graspnetAPI's array (``graspnetAPI/grasp.py``): one row of 17 float32 per grasp, ``score,
width, height, depth, rotation (3x3, row-major), translation (x, y, z), object id``, metres;
its rotation's columns are the approach, closing and third axes (our ``z, x, y``), ``width``
the opening, ``height`` the jaw size, ``depth`` how far the fingers reach past the centre
(:data:`GRASP_DEPTH_M`), object id ``-1`` (unknown). ``GraspGroup.from_npy`` reads the
``.npy`` file :func:`save_graspnet` writes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pegg.camera import PinholeCamera
from pegg.control.transforms import camera_grasp_rotation, make_pose, matrix_to_quaternion

__all__ = [
    "APPROACHES",
    "GRASPNET_COLUMNS",
    "GRASP_DEPTH_M",
    "grasp_poses",
    "graspnet_array",
    "pose_messages",
    "save_graspnet",
    "to_frame",
]

APPROACHES = ("camera", "normal")
"""The approach direction of a pose: the camera's optical axis or the table's normal."""
GRASPNET_COLUMNS = 17
GRASP_DEPTH_M = 0.02
"""graspnetAPI's grasp ``depth``: how far the fingers go past the centre along the approach
(metres; GraspNet's labels use 0.01 to 0.04)."""


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector, axis=-1, keepdims=True)


def grasp_poses(
    records: Sequence[dict[str, Any]],
    camera: PinholeCamera,
    approach: np.ndarray | None = None,
) -> np.ndarray:
    """``T_camera_grasp`` ``(N, 4, 4)`` of metric grasp records (module docstring).

    ``approach``: the approach direction ``(3,)`` in the camera frame (e.g. the fitted plane's
    normal, pointing away from the camera); default the optical axis ``(0, 0, 1)``. Records
    need ``x_m, y_m, z_m`` (a frame with intrinsics and depth); ``ValueError`` otherwise."""
    if any("x_m" not in r for r in records):
        raise ValueError("grasp_poses: the records need their camera-frame centre (intrinsics)")
    try:
        rotations = [
            camera_grasp_rotation(float(r["angle_rad"]), camera, approach) for r in records
        ]
    except ValueError as error:
        raise ValueError(f"grasp_poses: {error}") from error
    poses = np.zeros((len(records), 4, 4))
    for i, (record, rotation) in enumerate(zip(records, rotations, strict=True)):
        poses[i] = make_pose(rotation, [record["x_m"], record["y_m"], record["z_m"]])
    return poses


def to_frame(poses: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """Poses ``T_camera_grasp`` ``(N, 4, 4)`` in the frame of ``transform`` ``T_frame_camera``
    (``4x4``, metres; e.g. a robot's ``T_base_camera``): ``T_frame_camera @ T_camera_grasp``."""
    transform = np.asarray(transform, dtype=np.float64)
    if transform.shape != (4, 4) or not np.allclose(transform[3], (0, 0, 0, 1)):
        raise ValueError(f"to_frame: expected a 4x4 rigid transform, got {transform.tolist()}")
    return transform @ np.asarray(poses, dtype=np.float64)


def graspnet_array(
    records: Sequence[dict[str, Any]], poses: np.ndarray, grasp_depth_m: float = GRASP_DEPTH_M
) -> np.ndarray:
    """graspnetAPI's ``GraspGroup`` array ``(N, 17)`` float32 of metric records and their
    poses (module docstring)."""
    array = np.zeros((len(records), GRASPNET_COLUMNS), dtype=np.float32)
    for i, (record, pose) in enumerate(zip(records, poses, strict=True)):
        rotation = pose[:3, :3][:, [2, 0, 1]]  # approach, closing, third axis
        array[i, :4] = (record["quality"], record["opening_m"], record["jaw_m"], grasp_depth_m)
        array[i, 4:13] = rotation.reshape(-1)
        array[i, 13:16] = pose[:3, 3]
        array[i, 16] = -1
    return array


def save_graspnet(path: Path, array: np.ndarray) -> None:
    """Write a ``GraspGroup`` array as ``GraspGroup.save_npy`` does (``np.save``, float32)."""
    if array.ndim != 2 or array.shape[1] != GRASPNET_COLUMNS:
        raise ValueError(f"save_graspnet: expected (N, 17), got {array.shape}")
    np.save(path, np.ascontiguousarray(array, dtype=np.float32))


def pose_messages(
    records: Sequence[dict[str, Any]], poses: np.ndarray, frame_id: str, stamp_ns: int
) -> list[dict[str, Any]]:
    """One ``geometry_msgs/PoseStamped``-shaped dict per grasp (``header`` with ``frame_id``
    and ``stamp`` ``{sec, nanosec}``; ``pose`` with ``position`` ``{x, y, z}`` metres and
    ``orientation`` ``{x, y, z, w}``), plus the grasp's ``rank``, ``quality``, ``opening_m``
    and ``jaw_m``, best first."""
    stamp = {"sec": int(stamp_ns // 10**9), "nanosec": int(stamp_ns % 10**9)}
    messages = []
    for record, pose in zip(records, poses, strict=True):
        q = matrix_to_quaternion(pose[:3, :3])
        position = dict(zip("xyz", (float(v) for v in pose[:3, 3]), strict=True))
        messages.append(
            {
                "header": {"frame_id": frame_id, "stamp": stamp},
                "pose": {
                    "position": position,
                    "orientation": dict(zip("xyzw", (float(v) for v in q), strict=True)),
                },
                "rank": record["rank"],
                "quality": record["quality"],
                "opening_m": record["opening_m"],
                "jaw_m": record["jaw_m"],
            }
        )
    return messages
