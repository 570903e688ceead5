"""Position-based visual servoing (``docs/protocol.md`` section 12).

Each control cycle the pose error between the end effector and the target pose becomes a 6-D
velocity command ``(v, omega)``: ``v`` the linear velocity of the end-effector origin (m/s) and
``omega`` its angular velocity (rad/s), **both expressed in the world frame**. Each part is a
proportional law on the error (:func:`pegg.control.transforms.pose_error`), saturated by norm
(the direction is kept). :func:`to_end_effector_frame` re-expresses a command for a robot that
takes end-effector-frame twists.
"""

from __future__ import annotations

import math

import numpy as np

from pegg.control.transforms import axis_angle_to_matrix, make_pose, pose_error

__all__ = ["PBVSController", "integrate_pose", "saturate", "to_end_effector_frame"]


def saturate(vector: np.ndarray, limit: float) -> np.ndarray:
    """``vector`` scaled down to norm ``limit`` if longer (direction kept)."""
    norm = float(np.linalg.norm(vector))
    return vector * (limit / norm) if norm > limit else vector


def integrate_pose(pose: np.ndarray, velocity: np.ndarray, dt: float) -> np.ndarray:
    """``T_world_ee`` after applying the world-frame command ``velocity`` ``(6,)`` for ``dt``
    seconds: the origin moves by ``v dt``, the orientation turns by ``exp(omega dt)`` (left)."""
    velocity = np.asarray(velocity, dtype=np.float64)
    rotation = axis_angle_to_matrix(velocity[3:] * dt) @ pose[:3, :3]
    return make_pose(rotation, pose[:3, 3] + velocity[:3] * dt)


def to_end_effector_frame(velocity: np.ndarray, T_world_ee: np.ndarray) -> np.ndarray:
    """A world-frame command ``(v, omega)`` expressed in the end-effector frame."""
    rotation_t = np.asarray(T_world_ee, dtype=np.float64)[:3, :3].T
    velocity = np.asarray(velocity, dtype=np.float64)
    return np.concatenate([rotation_t @ velocity[:3], rotation_t @ velocity[3:]])


class PBVSController:
    """Proportional PBVS with saturation and a stop test.

    Args:
        gain_translation: linear gain (1/s) on the position error (metres).
        gain_rotation: angular gain (1/s) on the axis-angle error (rad).
        max_linear: largest commanded linear speed (m/s).
        max_angular: largest commanded angular speed (rad/s).
        tolerance_translation: position error (metres) under which the target is reached.
        tolerance_rotation: rotation error (rad) under which the target is reached.
    """

    def __init__(
        self,
        gain_translation: float = 2.0,
        gain_rotation: float = 2.0,
        max_linear: float = 0.25,
        max_angular: float = 1.5,
        tolerance_translation: float = 0.005,
        tolerance_rotation: float = math.radians(3.0),
    ) -> None:
        values = {
            "gain_translation": gain_translation,
            "gain_rotation": gain_rotation,
            "max_linear": max_linear,
            "max_angular": max_angular,
            "tolerance_translation": tolerance_translation,
            "tolerance_rotation": tolerance_rotation,
        }
        bad = [f"{name}={value}" for name, value in values.items() if not value > 0]
        if bad:
            raise ValueError(f"PBVSController: parameters must be positive; got {', '.join(bad)}")
        self.gain_translation = float(gain_translation)
        self.gain_rotation = float(gain_rotation)
        self.max_linear = float(max_linear)
        self.max_angular = float(max_angular)
        self.tolerance_translation = float(tolerance_translation)
        self.tolerance_rotation = float(tolerance_rotation)

    def command(self, T_world_ee: np.ndarray, T_world_target: np.ndarray) -> np.ndarray:
        """World-frame velocity ``(v, omega)`` ``(6,)`` driving the end effector to the target."""
        translation, rotation = pose_error(T_world_ee, T_world_target)
        return np.concatenate(
            [
                saturate(self.gain_translation * translation, self.max_linear),
                saturate(self.gain_rotation * rotation, self.max_angular),
            ]
        )

    def reached(self, T_world_ee: np.ndarray, T_world_target: np.ndarray) -> bool:
        """Whether both errors are within the tolerances."""
        translation, rotation = pose_error(T_world_ee, T_world_target)
        return bool(
            np.linalg.norm(translation) <= self.tolerance_translation
            and np.linalg.norm(rotation) <= self.tolerance_rotation
        )
