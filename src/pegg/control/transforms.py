"""Rigid transforms and image grasps in the world (``docs/protocol.md`` sections 1, 12).

Frames and units:

- Camera frame and intrinsics: :class:`pegg.camera.PinholeCamera` (``x`` right (``+col``), ``y``
  down (``+row``), ``z`` forward along the optical axis; pixel centres at integer
  ``(col, row)``; metres).
- Poses are ``4x4`` homogeneous matrices ``T_a_b`` mapping points of frame ``b`` into frame ``a``
  (``p_a = T_a_b @ p_b``). Rotations are ``3x3``; axis-angle vectors are ``axis * angle`` (rad).
- Grasp frame (also the gripper's end-effector frame): origin at the grasp point, ``x`` along the
  closing axis of the fingers, ``z`` the approach direction (into the scene), ``y = z x x``. Seen
  by a camera whose optical axis is the approach direction, a grasp at image angle ``theta``
  (positive anticlockwise on screen, rows down) has ``x = (cos theta, -sin theta, 0)`` in the
  camera frame, so ``R_camera_grasp = Rz(-theta)``.
- For a top-down camera, ``R_world_camera = Rz(psi) @ diag(1, -1, -1)`` (``psi`` the camera's yaw:
  image right is world ``(cos psi, sin psi)``) and the grasp's world yaw is ``psi + theta``: at
  ``psi = 0`` image right is world ``+x``, image up is world ``+y`` and the on-screen angle is the
  yaw about world ``+z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pegg.camera import WINDOW_RADIUS, PinholeCamera, robust_depth
from pegg.geometry import Grasps, wrap_angle
from pegg.inference.metric.plane import Plane

__all__ = [
    "WorldGrasp",
    "axis_angle_to_matrix",
    "camera_to_world",
    "camera_grasp_rotation",
    "grasp_rotation",
    "grasp_to_world",
    "image_grasp_to_world",
    "invert_pose",
    "make_pose",
    "matrix_to_axis_angle",
    "matrix_to_quaternion",
    "nearest_grasp_rotation",
    "pose_error",
    "quaternion_to_matrix",
    "robust_depth",
    "rotation_x",
    "rotation_y",
    "rotation_z",
    "table_plane",
    "world_to_pixel",
    "yaw_of",
]

TOP_DOWN = np.diag([1.0, -1.0, -1.0])
"""``R_world_camera`` of a camera looking straight down with image right = world ``+x``."""


# --- Rotations and poses ------------------------------------------------------------------------


def rotation_x(angle: float) -> np.ndarray:
    """Rotation by ``angle`` rad about ``x`` (right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation_y(angle: float) -> np.ndarray:
    """Rotation by ``angle`` rad about ``y`` (right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotation_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` rad about ``z`` (right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_pose(rotation: npt.ArrayLike, translation: npt.ArrayLike) -> np.ndarray:
    """``4x4`` pose from a ``3x3`` rotation and a ``(3,)`` translation (metres)."""
    pose = np.eye(4)
    pose[:3, :3] = np.asarray(rotation, dtype=np.float64)
    pose[:3, 3] = np.asarray(translation, dtype=np.float64)
    return pose


def invert_pose(pose: np.ndarray) -> np.ndarray:
    """Inverse of a rigid ``4x4`` pose: ``T_b_a`` from ``T_a_b``."""
    rotation = np.asarray(pose[:3, :3], dtype=np.float64)
    return make_pose(rotation.T, -rotation.T @ np.asarray(pose[:3, 3], dtype=np.float64))


def axis_angle_to_matrix(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix of an axis-angle vector ``(3,)`` (Rodrigues' formula)."""
    rotvec = np.asarray(rotvec, dtype=np.float64)
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.eye(3)
    k = rotvec / angle
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * skew + (1 - math.cos(angle)) * skew @ skew


def matrix_to_axis_angle(rotation: np.ndarray) -> np.ndarray:
    """Axis-angle vector ``(3,)`` of a rotation matrix, angle in ``[0, pi]`` (the log map)."""
    r = np.asarray(rotation, dtype=np.float64)
    cos_angle = float(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))
    angle = math.acos(cos_angle)
    vee = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / 2
    if angle < 1e-6:
        return vee
    if angle < math.pi - 1e-3:
        return vee * (angle / math.sin(angle))
    # Near pi, sin(angle) vanishes: take the axis from the symmetric part,
    # (R + R^T) / 2 = cos(angle) I + (1 - cos(angle)) k k^T.
    k_outer = ((r + r.T) / 2 - cos_angle * np.eye(3)) / (1 - cos_angle)
    axis = k_outer[int(np.argmax(np.diag(k_outer)))]
    axis = axis / np.linalg.norm(axis)
    if np.dot(axis, vee) < 0:
        axis = -axis
    return axis * angle


def pose_error(current: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Error from pose ``current`` to pose ``target`` (both ``T_world_x``), in the world frame:
    translation ``target - current`` (metres) and the axis-angle ``log(R_t R_c^T)`` (rad), the
    rotation that brings ``current`` onto ``target``."""
    current, target = np.asarray(current, np.float64), np.asarray(target, np.float64)
    translation = target[:3, 3] - current[:3, 3]
    rotation = matrix_to_axis_angle(target[:3, :3] @ current[:3, :3].T)
    return translation, rotation


def matrix_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(x, y, z, w)`` (pybullet's order) of a rotation matrix, ``w >= 0``."""
    r = np.asarray(rotation, dtype=np.float64)
    trace = np.trace(r)
    if trace > 0:
        s = 2 * math.sqrt(trace + 1)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * math.sqrt(1 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
        q[i] = s / 4
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
    quat = np.asarray(q)
    return quat if quat[3] >= 0 else -quat


def quaternion_to_matrix(quaternion: npt.ArrayLike) -> np.ndarray:
    """Rotation matrix of a quaternion ``(x, y, z, w)`` (normalised first)."""
    x, y, z, w = np.asarray(quaternion, dtype=np.float64) / np.linalg.norm(quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def nearest_grasp_rotation(rotation: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Of a grasp frame ``rotation`` and its twin turned by ``pi`` about the approach axis (the
    same grasp: grasps are symmetric under ``pi``), the one nearer to ``reference``."""
    rotation = np.asarray(rotation, dtype=np.float64)
    twin = rotation @ rotation_z(math.pi)
    reference_t = np.asarray(reference, dtype=np.float64).T
    angles = [np.linalg.norm(matrix_to_axis_angle(r @ reference_t)) for r in (rotation, twin)]
    return rotation if angles[0] <= angles[1] else twin


def yaw_of(rotation: np.ndarray) -> float:
    """Yaw (rad, in ``[-pi/2, pi/2)``) about world ``z`` of a grasp frame's closing axis ``x``,
    using the grasp's symmetry under ``pi``."""
    x_axis = np.asarray(rotation, dtype=np.float64)[:, 0]
    return float(wrap_angle(math.atan2(x_axis[1], x_axis[0])))


# --- Pixels, camera and world -------------------------------------------------------------------


def camera_to_world(points: np.ndarray, T_world_camera: np.ndarray) -> np.ndarray:
    """World points ``(..., 3)`` of camera-frame points ``(..., 3)`` (metres)."""
    points = np.asarray(points, dtype=np.float64)
    pose = np.asarray(T_world_camera, dtype=np.float64)
    return points @ pose[:3, :3].T + pose[:3, 3]


def world_to_pixel(
    points: np.ndarray, K: PinholeCamera, T_world_camera: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel ``(rows, cols)`` and z-depths ``(...,)`` of world points ``(..., 3)`` (metres):
    the inverse of ``K.back_project`` followed by :func:`camera_to_world`."""
    return K.project(camera_to_world(points, invert_pose(T_world_camera)))


def camera_grasp_rotation(
    theta: float, camera: PinholeCamera | None = None, approach: np.ndarray | None = None
) -> np.ndarray:
    """Camera-frame rotation ``(3, 3)`` of the grasp frame (module docstring) of a grasp at
    image angle ``theta`` (rad): ``z`` the approach, ``approach`` ``(3,)`` (e.g. the table
    plane's normal, pointing away from the camera; default the optical axis); ``x`` the
    closing axis, the image direction ``(cos theta, -sin theta)`` in ``(col, row)`` at constant
    depth (through ``camera``'s ``1/fx, 1/fy`` where given, square pixels otherwise) made
    orthogonal to ``z``; ``y = z x x``. With neither it is ``Rz(-theta)``."""
    z_axis = np.asarray((0.0, 0.0, 1.0) if approach is None else approach, np.float64)
    z_axis = z_axis / np.linalg.norm(z_axis)
    if not z_axis[2] > 0:
        raise ValueError(f"approach {z_axis.tolist()}: expected a direction away from the camera")
    fx, fy = (1.0, 1.0) if camera is None else (camera.fx, camera.fy)
    closing = np.array([math.cos(theta) / fx, -math.sin(theta) / fy, 0.0])
    x_axis = closing - (closing @ z_axis) * z_axis
    x_axis /= np.linalg.norm(x_axis)
    return np.stack([x_axis, np.cross(z_axis, x_axis), z_axis], axis=1)


def grasp_rotation(theta: float, R_world_camera: np.ndarray) -> np.ndarray:
    """World rotation of the grasp frame (module docstring) of a grasp at image angle ``theta``
    (rad) seen by a camera with orientation ``R_world_camera``:
    ``R_world_camera @ camera_grasp_rotation(theta)``, the approach along the optical axis."""
    return np.asarray(R_world_camera, dtype=np.float64) @ camera_grasp_rotation(float(theta))


@dataclass(frozen=True)
class WorldGrasp:
    """A grasp in the world frame.

    ``position`` ``(3,)``: the surface point seen at the grasp centre (metres); ``rotation``
    ``(3, 3)``: the grasp frame (``x`` closing axis, ``z`` approach); ``yaw``: the closing
    axis' angle about world ``z`` (rad, ``[-pi/2, pi/2)``); ``opening_m`` and ``jaw_m``: the
    opening and jaw size (metres); ``quality``; ``pixel`` ``(row, col)`` and ``depth_m`` where it
    was seen.
    """

    position: np.ndarray
    rotation: np.ndarray
    yaw: float
    opening_m: float
    jaw_m: float
    quality: float
    pixel: tuple[float, float]
    depth_m: float

    def pose(self) -> np.ndarray:
        """``T_world_grasp`` ``4x4``."""
        return make_pose(self.rotation, self.position)


def _scalar(x) -> float:
    return float(x.item() if hasattr(x, "item") else x)


def image_grasp_to_world(
    grasp: Grasps,
    depth: np.ndarray,
    K: PinholeCamera,
    T_world_camera: np.ndarray,
    window_radius: int = WINDOW_RADIUS,
) -> WorldGrasp | None:
    """The world grasp of a single image grasp (a :class:`pegg.geometry.Grasps` of length 1,
    pixels of the camera image described by ``K``).

    The centre is back-projected with the median depth of a ``(2 window_radius + 1)`` window
    (holes ignored) and moved into the world by ``T_world_camera``; pixel lengths become metres
    through the same depth (``length_px * depth / fx``). Returns ``None`` when every depth in
    the window is a hole.
    """
    if len(grasp) != 1:
        raise ValueError(f"image_grasp_to_world: expected one grasp, got {len(grasp)}")
    row, col = (_scalar(v) for v in grasp.centres[0])
    z = robust_depth(depth, row, col, window_radius)
    if not math.isfinite(z):
        return None
    quality = _scalar(grasp.quality[0]) if grasp.quality is not None else math.nan
    return grasp_to_world(
        K.back_project(row, col, z),
        _scalar(grasp.angles[0]),
        _scalar(grasp.openings[0]) * z / K.fx,
        _scalar(grasp.jaws[0]) * z / K.fx,
        quality,
        (row, col),
        T_world_camera,
    )


def grasp_to_world(
    centre_m: np.ndarray,
    theta: float,
    opening_m: float,
    jaw_m: float,
    quality: float,
    pixel: tuple[float, float],
    T_world_camera: np.ndarray,
) -> WorldGrasp:
    """The world grasp of a grasp seen at camera-frame point ``centre_m`` ``(3,)`` (metres),
    image angle ``theta`` (rad), with its opening and jaw size in metres, seen at ``pixel``
    ``(row, col)``."""
    pose = np.asarray(T_world_camera, dtype=np.float64)
    centre = np.asarray(centre_m, dtype=np.float64).reshape(3)
    rotation = grasp_rotation(float(theta), pose[:3, :3])
    return WorldGrasp(
        position=camera_to_world(centre, pose),
        rotation=rotation,
        yaw=yaw_of(rotation),
        opening_m=float(opening_m),
        jaw_m=float(jaw_m),
        quality=float(quality),
        pixel=(float(pixel[0]), float(pixel[1])),
        depth_m=float(centre[2]),
    )


def table_plane(T_world_camera: np.ndarray, table_z: float = 0.0) -> Plane:
    """The horizontal table ``z = table_z`` (world, metres) as the camera-frame
    :class:`~pegg.inference.metric.plane.Plane` the metric path takes: a world point ``R p + t``
    lies on it when ``-R[2] . p = t_z - table_z``, so the normal (away from the camera) is
    ``-R[2]`` and the camera's distance ``t_z - table_z``. A camera below the table or not
    looking down at it is a ``ValueError``."""
    pose = np.asarray(T_world_camera, dtype=np.float64)
    normal = -pose[2, :3]
    distance = float(pose[2, 3] - table_z)
    if not (distance > 0 and normal[2] > 1e-3):
        raise ValueError(
            f"table_plane: the camera ({distance:.3g} m above the table, optical axis "
            f"{-normal[2]:+.3g} along world z) does not look down at the table z = {table_z:g} m"
        )
    return Plane(normal / np.linalg.norm(normal), distance, 1.0)
