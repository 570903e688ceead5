"""Hand-eye calibration from ChArUco board views, and grasps in the robot's base frame.

Frames and poses follow :mod:`pegg.control.transforms`: ``T_a_b`` is a ``4x4`` pose mapping
points of frame ``b`` into frame ``a`` (metres). The robot reports ``T_base_gripper`` (its
flange or tool frame in its base frame) for each view; the board's pose in the camera,
``T_camera_board``, comes from its detected ChArUco corners (:func:`board_view`: OpenCV's
``CharucoDetector``, then ``solvePnP`` with the camera's intrinsics, no lens distortion: give
undistorted images).

Two set-ups, one unknown ``X`` each:

- ``eye_in_hand``: the camera rides on the gripper, the board lies still in the workspace;
  ``X = T_gripper_camera``. For any two views ``i, j``: ``A X = X B`` with
  ``A = inv(T_base_gripper_j) T_base_gripper_i`` and ``B = T_camera_board_j inv(T_camera_board_i)``.
- ``eye_to_hand``: the camera stands still, the gripper holds the board;
  ``X = T_base_camera``, ``A = T_base_gripper_j inv(T_base_gripper_i)``, the same ``B``.

:func:`calibrate_hand_eye` solves with every method of ``cv2.calibrateHandEye``
(:data:`METHODS`), scores each by how well its ``X`` satisfies ``A X = X B`` over every pair of
views (:class:`Residuals`: the rotation, degrees, and translation, millimetres, of
``inv(A X) X B``) and keeps the one of the smallest RMS translation residual (then rotation).
:func:`write_hand_eye` stores the result as JSON; :func:`read_hand_eye` reads it back.

:func:`grasp_in_base` turns a camera-frame grasp (what the metric-scale predictor gives:
centre in metres, image angle, opening in metres) and the robot's current pose into a pose in
the base frame (:class:`BaseGrasp`).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from pegg import atomic
from pegg.camera import PinholeCamera
from pegg.control.transforms import (
    grasp_rotation,
    invert_pose,
    make_pose,
    matrix_to_axis_angle,
    quaternion_to_matrix,
)
from pegg.inference.errors import InputError

__all__ = [
    "METHODS",
    "SETUPS",
    "BaseGrasp",
    "BoardView",
    "CharucoBoard",
    "HandEye",
    "HandEyeError",
    "Residuals",
    "RobotPose",
    "base_grasps",
    "board_view",
    "calibrate_hand_eye",
    "grasp_in_base",
    "hand_eye_residuals",
    "read_hand_eye",
    "read_robot_poses",
    "write_hand_eye",
]

SETUPS = ("eye_in_hand", "eye_to_hand")
"""Where the camera is: on the gripper (``eye_in_hand``) or standing still (``eye_to_hand``)."""
METHODS = {
    "TSAI": cv2.CALIB_HAND_EYE_TSAI,
    "PARK": cv2.CALIB_HAND_EYE_PARK,
    "HORAUD": cv2.CALIB_HAND_EYE_HORAUD,
    "ANDREFF": cv2.CALIB_HAND_EYE_ANDREFF,
    "DANIILIDIS": cv2.CALIB_HAND_EYE_DANIILIDIS,
}
"""Every solver of ``cv2.calibrateHandEye``, by name."""
TRANSFORM_OF = {"eye_in_hand": "T_gripper_camera", "eye_to_hand": "T_base_camera"}
"""The transform each set-up solves for (module docstring)."""
MIN_VIEWS = 3
"""``cv2.calibrateHandEye`` needs at least three views (two motions)."""
MAX_ROBOT_TRANSLATION_M = 5.0
"""A robot pose farther than this from the base (metres) is taken for millimetres."""


class HandEyeError(InputError):
    """Calibration input that cannot give a transform: too few usable views, poses and images
    that do not pair, a pose that is not rigid."""

    kind = "calibration error"


# --- The board ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class CharucoBoard:
    """A ChArUco board of ``squares_x x squares_y`` chessboard squares of side ``square_m``,
    markers of side ``marker_m`` (metres), from the ArUco dictionary ``dictionary`` (a name of
    ``cv2.aruco``, e.g. ``DICT_5X5_100``). Board frame: origin at the outer corner of the first
    square, ``x`` along the squares' columns, ``y`` along their rows, ``z = x × y`` (into the
    board, seen from its printed side)."""

    squares_x: int
    squares_y: int
    square_m: float
    marker_m: float
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if self.squares_x < 2 or self.squares_y < 2:
            raise InputError(
                f"board {self.squares_x}x{self.squares_y}: expected at least 2x2 squares"
            )
        if not 0 < self.marker_m < self.square_m:
            raise InputError(
                f"board: marker side {self.marker_m:g} m must be > 0 and smaller than the "
                f"square side {self.square_m:g} m"
            )
        if not hasattr(cv2.aruco, self.dictionary):
            raise InputError(
                f"board dictionary {self.dictionary!r}: not an ArUco dictionary of OpenCV "
                "(e.g. DICT_4X4_50, DICT_5X5_100, DICT_6X6_250)"
            )

    def opencv(self) -> Any:
        """The ``cv2.aruco.CharucoBoard``."""
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary
        )

    def corners_m(self) -> np.ndarray:
        """The inner chessboard corners ``(N, 3)`` in the board frame (metres), by id."""
        return np.asarray(self.opencv().getChessboardCorners(), dtype=np.float64).reshape(-1, 3)

    def to_json(self) -> dict[str, Any]:
        return {
            "squares_x": self.squares_x,
            "squares_y": self.squares_y,
            "square_m": self.square_m,
            "marker_m": self.marker_m,
            "dictionary": self.dictionary,
        }


def camera_matrix(camera: PinholeCamera) -> np.ndarray:
    """OpenCV's ``3x3`` camera matrix of ``camera`` (both use pixel centres at integers)."""
    return np.array(
        [[camera.fx, 0.0, camera.cx], [0.0, camera.fy, camera.cy], [0.0, 0.0, 1.0]],
        dtype=np.float64,
    )


@dataclass(frozen=True)
class BoardView:
    """The board seen in one image: ``T_camera_board`` ``4x4`` (metres), the ``ids`` and pixel
    ``corners_px`` ``(N, 2)`` ``(col, row)`` of the corners it was found from, and their RMS
    reprojection error ``reprojection_px``."""

    T_camera_board: np.ndarray
    ids: np.ndarray
    corners_px: np.ndarray
    reprojection_px: float


def board_pose(
    ids: npt.ArrayLike,
    corners_px: npt.ArrayLike,
    board: CharucoBoard,
    camera: PinholeCamera,
    min_corners: int = 6,
) -> BoardView | None:
    """The board's pose from corners ``corners_px`` ``(N, 2)`` ``(col, row)`` of ids ``ids``
    (``cv2.solvePnP``, iterative, then a Levenberg-Marquardt refinement); ``None`` with fewer
    than ``min_corners`` corners or when the solver fails."""
    ids = np.asarray(ids, dtype=np.int64).ravel()
    image_points = np.asarray(corners_px, dtype=np.float64).reshape(-1, 2)
    if len(ids) < max(min_corners, 4):
        return None
    object_points = board.corners_m()[ids]
    k = camera_matrix(camera)
    ok, rvec, tvec = cv2.solvePnP(object_points, image_points, k, None)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(object_points, image_points, k, None, rvec, tvec)
    projected = cv2.projectPoints(object_points, rvec, tvec, k, None)[0].reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum((projected - image_points) ** 2, axis=1))))
    pose = make_pose(cv2.Rodrigues(rvec)[0], tvec.ravel())
    return BoardView(pose, ids, image_points, rms)


def board_view(
    image: np.ndarray, board: CharucoBoard, camera: PinholeCamera, min_corners: int = 6
) -> BoardView | None:
    """The board's pose in a grey or colour ``image`` of ``camera``: its ChArUco corners
    (``cv2.aruco.CharucoDetector``, sub-pixel) and :func:`board_pose`; ``None`` when fewer than
    ``min_corners`` corners are found."""
    if image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.shape[:2] != (camera.height, camera.width):
        raise InputError(
            f"board image {image.shape[1]}x{image.shape[0]}: the intrinsics describe a "
            f"{camera.width}x{camera.height} image"
        )
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board.opencv()).detectBoard(image)
    if corners is None or ids is None:
        return None
    return board_pose(ids, corners, board, camera, min_corners)


# --- Robot poses --------------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotPose:
    """One robot pose ``T_base_gripper`` ``4x4`` (metres) and the board image taken there
    (``None``: paired by order)."""

    T_base_gripper: np.ndarray
    image: str | None = None


_MATRIX_KEYS = ("T_base_gripper", "matrix", "pose")
_QUATERNION_KEYS = ("quaternion", "orientation")
_CSV_MATRIX = [f"m{r}{c}" for r in range(4) for c in range(4)]
_CSV_QUATERNION = ["x", "y", "z", "qx", "qy", "qz", "qw"]
_POSE_FORMS = (
    "a 4x4 matrix (nested or 16 numbers, row-major), or an object with T_base_gripper (or "
    "matrix) or position [x, y, z] + quaternion [x, y, z, w], and optionally image"
)


def _rigid(matrix: Any, where: str) -> np.ndarray:
    try:
        pose = np.asarray(matrix, dtype=np.float64)
    except (TypeError, ValueError):
        raise HandEyeError(f"{where}: expected numbers, {_POSE_FORMS}") from None
    if pose.size == 16:
        pose = pose.reshape(4, 4)
    elif pose.size == 12:
        pose = np.vstack([pose.reshape(3, 4), [0.0, 0.0, 0.0, 1.0]])
    else:
        raise HandEyeError(f"{where}: {pose.size} numbers, expected {_POSE_FORMS}")
    rotation = pose[:3, :3]
    if (
        not np.all(np.isfinite(pose))
        or np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-3
        or np.linalg.det(rotation) < 0
        or np.abs(pose[3] - [0, 0, 0, 1]).max() > 1e-9
    ):
        raise HandEyeError(
            f"{where}: not a rigid pose (the rotation part must be orthonormal with "
            "determinant +1, the last row 0 0 0 1)"
        )
    distance = float(np.linalg.norm(pose[:3, 3]))
    if distance > MAX_ROBOT_TRANSLATION_M:
        raise HandEyeError(
            f"{where}: the gripper lies {distance:.4g} from the base, more than "
            f"{MAX_ROBOT_TRANSLATION_M:g} m; give translations in metres (millimetres / 1000)"
        )
    return pose


def _entry_pose(entry: Any, where: str) -> RobotPose:
    if not isinstance(entry, dict):
        return RobotPose(_rigid(entry, where))
    image = entry.get("image")
    image = None if image is None else str(image)
    for key in _MATRIX_KEYS:
        if key in entry:
            return RobotPose(_rigid(entry[key], f"{where} {key}"), image)
    quaternion = next((entry[k] for k in _QUATERNION_KEYS if k in entry), None)
    if "position" in entry and quaternion is not None:
        try:
            rotation = quaternion_to_matrix(np.asarray(quaternion, dtype=np.float64))
            pose = make_pose(rotation, np.asarray(entry["position"], dtype=np.float64))
        except (TypeError, ValueError):
            raise HandEyeError(
                f"{where}: position needs 3 numbers and quaternion 4 (x, y, z, w)"
            ) from None
        return RobotPose(_rigid(pose, where), image)
    raise HandEyeError(f"{where}: expected {_POSE_FORMS}")


def _read_csv(path: Path) -> list[RobotPose]:
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    columns = set(rows[0]) if rows else set()
    if set(_CSV_MATRIX) <= columns:
        names = _CSV_MATRIX
    elif set(_CSV_QUATERNION) <= columns:
        names = _CSV_QUATERNION
    else:
        raise HandEyeError(
            f"{path}: expected a header with m00 ... m33 (the 4x4, row-major) or x, y, z, qx, "
            "qy, qz, qw (metres, quaternion), and optionally image"
        )
    poses = []
    for line, row in enumerate(rows, start=2):
        where = f"{path} line {line}"
        try:
            values = [float(row[n]) for n in names]
        except (TypeError, ValueError):
            raise HandEyeError(f"{where}: {', '.join(names)} must be numbers") from None
        if names is _CSV_QUATERNION:
            pose = make_pose(quaternion_to_matrix(values[3:]), values[:3])
        else:
            pose = np.asarray(values).reshape(4, 4)
        poses.append(RobotPose(_rigid(pose, where), row.get("image") or None))
    return poses


def read_robot_poses(path: str | Path) -> list[RobotPose]:
    """The robot poses ``T_base_gripper`` (metres) in a JSON, YAML or CSV file.

    JSON / YAML: a list (or ``{"poses": [...]}``) whose entries are each a ``4x4`` matrix
    (nested or 16 numbers, row-major), or an object with ``T_base_gripper`` (or ``matrix``) or
    ``position`` ``[x, y, z]`` + ``quaternion`` ``[x, y, z, w]``, and optionally ``image`` (the
    board image taken there). CSV: a header with ``m00 ... m33`` or ``x, y, z, qx, qy, qz, qw``
    and optionally ``image``. Anything else is a :class:`HandEyeError` naming the entry."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise HandEyeError(f"--poses {path}: cannot be read ({error.strerror})") from None
    suffix = path.suffix.lower()
    if suffix == ".csv":
        poses = _read_csv(path)
    else:
        try:
            if suffix in (".yaml", ".yml"):
                import yaml

                data = yaml.safe_load(text)
            else:
                data = json.loads(text)
        except Exception as error:  # JSONDecodeError, yaml.YAMLError
            raise HandEyeError(
                f"--poses {path}: not readable as {suffix.lstrip('.') or 'JSON'} "
                f"({type(error).__name__})"
            ) from None
        if isinstance(data, dict) and "poses" in data:
            data = data["poses"]
        if not isinstance(data, list):
            raise HandEyeError(f"--poses {path}: expected a list of poses (or 'poses': [...])")
        poses = [_entry_pose(e, f"{path} pose {i}") for i, e in enumerate(data)]
    if len(poses) < MIN_VIEWS:
        raise HandEyeError(f"--poses {path}: {len(poses)} pose(s), expected at least {MIN_VIEWS}")
    return poses


# --- Calibration --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Residuals:
    """How far a transform ``X`` is from ``A X = X B`` over ``pairs`` pairs of views: RMS and
    largest rotation (degrees) and translation (millimetres) of ``inv(A X) X B``."""

    rotation_deg_rms: float
    rotation_deg_max: float
    translation_mm_rms: float
    translation_mm_max: float
    pairs: int

    def to_json(self) -> dict[str, float]:
        return {
            "rotation_deg_rms": self.rotation_deg_rms,
            "rotation_deg_max": self.rotation_deg_max,
            "translation_mm_rms": self.translation_mm_rms,
            "translation_mm_max": self.translation_mm_max,
            "pairs": self.pairs,
        }

    def line(self) -> str:
        return (
            f"rotation {self.rotation_deg_rms:.3f} deg RMS ({self.rotation_deg_max:.3f} max), "
            f"translation {self.translation_mm_rms:.2f} mm RMS ({self.translation_mm_max:.2f} max)"
        )


def _motions(
    T_base_gripper: Sequence[np.ndarray], setup: str
) -> list[np.ndarray]:  # the poses the solver takes as "gripper to base"
    if setup not in SETUPS:
        raise InputError(f"setup {setup!r}: expected one of {', '.join(SETUPS)}")
    poses = [np.asarray(p, dtype=np.float64) for p in T_base_gripper]
    return poses if setup == "eye_in_hand" else [invert_pose(p) for p in poses]


def hand_eye_residuals(
    X: np.ndarray,
    T_base_gripper: Sequence[np.ndarray],
    T_camera_board: Sequence[np.ndarray],
    setup: str,
) -> Residuals:
    """The :class:`Residuals` of ``X`` over every pair of views (module docstring)."""
    hands = _motions(T_base_gripper, setup)
    boards = [np.asarray(p, dtype=np.float64) for p in T_camera_board]
    rotations, translations = [], []
    for i in range(len(hands)):
        for j in range(i + 1, len(hands)):
            a = invert_pose(hands[j]) @ hands[i]
            b = boards[j] @ invert_pose(boards[i])
            error = invert_pose(a @ X) @ X @ b
            rotations.append(math.degrees(float(np.linalg.norm(matrix_to_axis_angle(error)))))
            translations.append(1000.0 * float(np.linalg.norm(error[:3, 3])))
    r, t = np.asarray(rotations), np.asarray(translations)
    return Residuals(
        float(np.sqrt(np.mean(r**2))),
        float(r.max()),
        float(np.sqrt(np.mean(t**2))),
        float(t.max()),
        len(r),
    )


@dataclass(frozen=True)
class HandEye:
    """A hand-eye calibration: ``matrix`` ``4x4`` is ``T_gripper_camera`` (``eye_in_hand``) or
    ``T_base_camera`` (``eye_to_hand``), solved by ``method``; ``residuals`` per method that
    gave a transform; ``views``: counts (``poses``, ``used``) and the views ``skipped`` and
    why; ``camera`` and ``board``: what it was calibrated with (JSON, may be empty)."""

    setup: str
    matrix: np.ndarray
    method: str
    residuals: dict[str, Residuals]
    views: dict[str, Any] = field(default_factory=dict)
    camera: dict[str, Any] = field(default_factory=dict)
    board: dict[str, Any] = field(default_factory=dict)

    @property
    def transform(self) -> str:
        """The name of :attr:`matrix`: ``T_gripper_camera`` or ``T_base_camera``."""
        return TRANSFORM_OF[self.setup]

    def T_base_camera(self, T_base_gripper: np.ndarray | None = None) -> np.ndarray:
        """The camera's pose in the base frame; eye-in-hand needs the robot's pose
        ``T_base_gripper`` when the frame was taken (an eye-to-hand camera ignores it)."""
        if self.setup == "eye_to_hand":
            return self.matrix.copy()
        if T_base_gripper is None:
            raise InputError(
                "T_base_gripper: an eye-in-hand camera's pose needs the robot's pose at the frame"
            )
        return _rigid(T_base_gripper, "T_base_gripper") @ self.matrix

    def to_json(self) -> dict[str, Any]:
        return {
            "setup": self.setup,
            "transform": self.transform,
            "matrix": self.matrix.tolist(),
            "method": self.method,
            "residuals": {name: r.to_json() for name, r in self.residuals.items()},
            "views": self.views,
            "camera": self.camera,
            "board": self.board,
        }


def _solve(hands: list[np.ndarray], boards: list[np.ndarray], method: int) -> np.ndarray | None:
    try:
        rotation, translation = cv2.calibrateHandEye(
            [h[:3, :3] for h in hands],
            [h[:3, 3].reshape(3, 1) for h in hands],
            [b[:3, :3] for b in boards],
            [b[:3, 3].reshape(3, 1) for b in boards],
            method=method,
        )
    except cv2.error:
        return None
    pose = make_pose(rotation, np.asarray(translation).ravel())
    rotation = pose[:3, :3]
    if not np.all(np.isfinite(pose)) or np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-6:
        return None
    return pose


def calibrate_hand_eye(
    T_base_gripper: Sequence[np.ndarray],
    T_camera_board: Sequence[np.ndarray],
    setup: str = "eye_in_hand",
    methods: Iterable[str] = tuple(METHODS),
    views: dict[str, Any] | None = None,
) -> HandEye:
    """Solve ``A X = X B`` with each of ``methods`` (:data:`METHODS`) from the robot poses and
    the board poses of the same views (module docstring) and keep the one of the smallest RMS
    translation residual, then rotation. A method that fails or gives a non-rigid ``X`` is left
    out; when all fail, :class:`HandEyeError`."""
    if len(T_base_gripper) != len(T_camera_board):
        raise HandEyeError(
            f"{len(T_base_gripper)} robot poses but {len(T_camera_board)} board poses"
        )
    if len(T_base_gripper) < MIN_VIEWS:
        raise HandEyeError(
            f"{len(T_base_gripper)} usable view(s); hand-eye calibration needs at least "
            f"{MIN_VIEWS} (10-20 with varied rotations give a good one)"
        )
    hands = _motions(T_base_gripper, setup)
    boards = [np.asarray(p, dtype=np.float64) for p in T_camera_board]
    solved: dict[str, np.ndarray] = {}
    residuals: dict[str, Residuals] = {}
    for name in methods:
        if name not in METHODS:
            raise InputError(f"method {name!r}: expected one of {', '.join(METHODS)}")
        pose = _solve(hands, boards, METHODS[name])
        if pose is not None:
            solved[name] = pose
            residuals[name] = hand_eye_residuals(pose, T_base_gripper, boards, setup)
    if not solved:
        raise HandEyeError(
            "no method of cv2.calibrateHandEye gave a transform; vary the gripper's rotation "
            "between views (about two different axes, tens of degrees)"
        )
    best = min(
        residuals, key=lambda n: (residuals[n].translation_mm_rms, residuals[n].rotation_deg_rms)
    )
    counts = {"poses": len(boards), "used": len(boards), **(views or {})}
    return HandEye(setup, solved[best], best, residuals, counts)


def write_hand_eye(path: str | Path, result: HandEye) -> Path:
    """Write ``result`` as JSON (:meth:`HandEye.to_json`), replacing ``path`` whole."""
    return atomic.write_json(path, result.to_json(), indent=2)


def read_hand_eye(path: str | Path) -> HandEye:
    """A transform file of :func:`write_hand_eye`; anything else is an :class:`InputError`
    naming the file and the field."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: not a readable JSON file ({type(error).__name__})") from None
    if not isinstance(data, dict) or data.get("setup") not in SETUPS or "matrix" not in data:
        raise InputError(
            f"{path}: expected a pegg-calibrate transform file (setup: {' or '.join(SETUPS)}, "
            "matrix: 4x4)"
        )
    matrix = _rigid(data["matrix"], f"{path} matrix")
    residuals = {
        name: Residuals(**values) for name, values in (data.get("residuals") or {}).items()
    }
    return HandEye(
        data["setup"],
        matrix,
        str(data.get("method", "")),
        residuals,
        dict(data.get("views") or {}),
        dict(data.get("camera") or {}),
        dict(data.get("board") or {}),
    )


# --- Grasps in the base frame -------------------------------------------------------------------


@dataclass(frozen=True)
class BaseGrasp:
    """A grasp in the robot's base frame.

    ``pose`` ``4x4`` ``T_base_grasp`` (metres), the grasp frame of
    :mod:`pegg.control.transforms`: column 0 the closing axis (the direction the fingers close
    along, either way: a grasp is symmetric under a half turn about the approach axis),
    column 1 ``z × x``, column 2 the approach axis (the camera's optical axis, from the camera
    into the scene), column 3 the grasp point: the surface point seen at the grasp centre moved
    ``depth_m`` along the approach axis. ``opening_m``: the gripper's opening (metres);
    ``depth_m``: the grasp depth, how far past the seen surface the grasp point lies;
    ``quality``: the network's (``nan`` if not given)."""

    pose: np.ndarray
    opening_m: float
    depth_m: float
    quality: float = math.nan

    @property
    def position(self) -> np.ndarray:
        return self.pose[:3, 3].copy()

    @property
    def closing_axis(self) -> np.ndarray:
        return self.pose[:3, 0].copy()

    @property
    def approach_axis(self) -> np.ndarray:
        return self.pose[:3, 2].copy()


def grasp_in_base(
    centre_m: npt.ArrayLike,
    angle_rad: float,
    opening_m: float,
    hand_eye: HandEye,
    T_base_gripper: np.ndarray | None = None,
    depth_m: float = 0.0,
    quality: float = math.nan,
) -> BaseGrasp:
    """The base-frame pose of a camera-frame grasp: ``centre_m`` ``(3,)`` the surface point
    seen at its centre (camera frame, metres: x right, y down, z forward), ``angle_rad`` its
    image angle (``docs/protocol.md`` section 1), ``opening_m``, the grasp depth ``depth_m``;
    with the calibration ``hand_eye`` and, eye-in-hand, the robot's pose ``T_base_gripper``
    when the frame was taken (:class:`BaseGrasp`)."""
    T_base_camera = hand_eye.T_base_camera(T_base_gripper)
    R_camera_grasp = grasp_rotation(float(angle_rad), np.eye(3))
    point = (
        np.asarray(centre_m, dtype=np.float64).reshape(3) + float(depth_m) * R_camera_grasp[:, 2]
    )
    T_camera_grasp = make_pose(R_camera_grasp, point)
    return BaseGrasp(T_base_camera @ T_camera_grasp, float(opening_m), float(depth_m), quality)


class _MetricGrasps(Protocol):
    centres_m: np.ndarray
    openings_m: np.ndarray

    @property
    def grasps(self) -> Any: ...


def base_grasps(
    prediction: _MetricGrasps,
    hand_eye: HandEye,
    T_base_gripper: np.ndarray | None = None,
    depth_m: float = 0.0,
) -> list[BaseGrasp]:
    """:func:`grasp_in_base` of every grasp of a metric-scale prediction
    (:class:`pegg.inference.result.Prediction`), best first."""
    g = prediction.grasps
    quality = g.quality if g.quality is not None else np.full(len(g), math.nan)
    return [
        grasp_in_base(
            prediction.centres_m[i],
            float(g.angles[i]),
            float(prediction.openings_m[i]),
            hand_eye,
            T_base_gripper,
            depth_m,
            float(quality[i]),
        )
        for i in range(len(g))
    ]


# --- From files ---------------------------------------------------------------------------------

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
"""The board image files :func:`calibrate_from_files` reads from a folder."""


def _board_images(poses: list[RobotPose], images: Path, poses_file: Path) -> list[Path]:
    named = [p.image for p in poses]
    if all(n is not None for n in named):
        folder = images if images.is_dir() else poses_file.parent
        paths = [folder / str(n) for n in named]
        missing = [str(p) for p in paths if not p.is_file()]
        if missing:
            raise HandEyeError(f"{poses_file}: board image(s) not found: {', '.join(missing[:3])}")
        return paths
    if any(n is not None for n in named):
        raise HandEyeError(f"{poses_file}: name an image in every pose or in none")
    if not images.is_dir():
        raise HandEyeError(f"--images {images}: expected a folder of board images")
    paths = sorted(p for p in images.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if len(paths) != len(poses):
        raise HandEyeError(
            f"--images {images}: {len(paths)} image(s) for {len(poses)} pose(s) in "
            f"{poses_file}; pairing by sorted name needs one image per pose (or name each "
            "pose's image)"
        )
    return paths


def calibrate_from_files(
    poses_file: str | Path,
    images: str | Path,
    camera: PinholeCamera,
    board: CharucoBoard,
    setup: str = "eye_in_hand",
    min_corners: int = 6,
) -> HandEye:
    """Calibrate from a robot-pose file (:func:`read_robot_poses`) and its board images (named
    in the file, else the sorted images of the folder ``images``, one per pose), seen by
    ``camera``. Views where the board shows fewer than ``min_corners`` corners are skipped and
    listed in :attr:`HandEye.views`."""
    poses_file, images = Path(poses_file), Path(images)
    poses = read_robot_poses(poses_file)
    paths = _board_images(poses, images, poses_file)
    hands, boards, skipped, reprojection = [], [], [], []
    for pose, path in zip(poses, paths, strict=True):
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise HandEyeError(f"{path}: not a readable image")
        view = board_view(image, board, camera, min_corners)
        if view is None:
            skipped.append(f"{path.name}: fewer than {min_corners} board corners found")
            continue
        hands.append(pose.T_base_gripper)
        boards.append(view.T_camera_board)
        reprojection.append(view.reprojection_px)
    counts = {
        "poses": len(poses),
        "used": len(boards),
        "skipped": skipped,
        "reprojection_px_rms": float(np.sqrt(np.mean(np.square(reprojection))))
        if reprojection
        else math.nan,
    }
    result = calibrate_hand_eye(hands, boards, setup, views=counts)
    return HandEye(
        result.setup,
        result.matrix,
        result.method,
        result.residuals,
        counts,
        camera.to_json(),
        board.to_json(),
    )
