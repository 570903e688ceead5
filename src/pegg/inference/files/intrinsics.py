"""Camera intrinsics from the files cameras and toolkits write, read into one type.

:func:`read_intrinsics` recognises, by content (not by name):

- ``fx, fy, cx, cy`` in a JSON or YAML mapping (pegg's and the synthetic data's
  ``camera.json``), optionally ``width``, ``height``;
- RealSense's ``fx, fy, ppx, ppy`` (the SDK's ``rs.intrinsics`` names, as its JSON exports
  write them), optionally ``width``, ``height``;
- a 3x3 camera matrix ``K`` / ``k`` / ``camera_matrix`` / ``intrinsic_matrix`` (nested rows or
  nine numbers, row-major) in JSON or YAML, with ``width``/``height`` or
  ``image_width``/``image_height``; this covers a ROS ``CameraInfo`` message dumped to YAML
  (``K`` in ROS 1, ``k`` in ROS 2), ``camera_calibration``'s YAML (``camera_matrix: {rows,
  cols, data}``) and OpenCV's ``FileStorage`` YAML (``%YAML:1.0``, ``!!opencv-matrix``);
- Open3D's ``PinholeCameraIntrinsic`` JSON (``intrinsic_matrix``: nine numbers, column-major,
  with ``width`` and ``height``);
- GraspNet-1Billion's ``meta.mat`` (MATLAB: ``intrinsic_matrix`` 3x3 and ``factor_depth``,
  depth units per metre, read with ``scipy.io.loadmat``) and its scenes' ``camK.npy`` (a 3x3
  matrix saved with ``np.save``).

A JSON or YAML file may hold its mapping one level down, under ``color`` (``colour``, ``rgb``,
``intrinsics``, ``color_intrinsics``, ``camera``: the first present), as per-stream exports
write them. A camera matrix must be one (zero skew terms below the diagonal, last row ``0 0 1``): a
column-major matrix read row-major, or the reverse, is refused rather than used. Every number
must be finite, focal lengths at least 1 px. A ROS ``CameraInfo`` message (any object with
``k`` or ``K``, ``width``, ``height``) is read by :func:`intrinsics_from_message`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pegg.inference.errors import IntrinsicsError

__all__ = [
    "FORMATS",
    "MAX_INTRINSICS_BYTES",
    "Intrinsics",
    "intrinsics_from_message",
    "intrinsics_from_values",
    "read_intrinsics",
]

FORMATS = (
    "fx/fy/cx/cy JSON or YAML",
    "RealSense fx/fy/ppx/ppy",
    "3x3 K or camera_matrix (JSON, OpenCV YAML)",
    "ROS CameraInfo YAML (camera_calibration's or the message's K/k)",
    "Open3D PinholeCameraIntrinsic JSON",
    "GraspNet meta.mat",
    "3x3 K as .npy (GraspNet camK.npy)",
)
"""The formats :func:`read_intrinsics` reads, as its refusal names them."""
MAX_INTRINSICS_BYTES = 16 * 2**20  # an intrinsics file is a few kB; a meta.mat tens of kB
MIN_FOCAL_PX = 1.0  # below, the field of view of any image approaches 180 degrees
MAX_FOCAL_PX = 1e6  # above, a 10,000 px image would see less than 0.6 degrees
MATRIX_KEYS = ("K", "k", "camera_matrix", "intrinsic_matrix", "cameraMatrix")
WIDTH_KEYS = ("width", "image_width")
NESTED_KEYS = ("color", "colour", "rgb", "intrinsics", "color_intrinsics", "camera")
"""Keys a file may hold its (colour camera's) intrinsics under, in this order."""
HEIGHT_KEYS = ("height", "image_height")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics read from ``source``: ``values`` holds ``fx``, ``fy``, ``cx``, ``cy``
    (pixels) and, where the file states them, ``width`` and ``height``; ``format`` names the
    format read (:data:`FORMATS`); ``depth_scale``: metres per depth unit where the file states
    it (GraspNet's ``factor_depth``), else ``None``."""

    values: dict[str, float]
    source: Path
    format: str = FORMATS[0]
    depth_scale: float | None = None
    origin: str | None = None

    def describe(self) -> str:
        """Where the intrinsics came from, for messages: ``--intrinsics FILE (FORMAT)``, or
        ``origin`` (e.g. a bag's CameraInfo topic) where they came from no file."""
        return self.origin or f"--intrinsics {self.source} ({self.format})"


def _refuse(where: str, message: str) -> IntrinsicsError:
    return IntrinsicsError(f"{where}: {message}")


def _number(value: Any, field: str, where: str) -> float:
    """``value`` as a finite float; a boolean, string or non-finite value is refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise _refuse(where, f"{field} is {json.dumps(value, default=str)[:40]}; expected a number")
    number = float(value)
    if not math.isfinite(number):
        raise _refuse(where, f"{field} is {number}; expected a finite number")
    return number


def intrinsics_from_values(
    values: Mapping[str, Any],
    source: Path,
    format: str,
    where: str | None = None,
    depth_scale: float | None = None,
    origin: str | None = None,
) -> Intrinsics:
    """Checked :class:`Intrinsics` of ``fx, fy, cx, cy`` (and optional ``width``, ``height``)
    in ``values``; ``where`` names the origin in messages (default ``--intrinsics SOURCE``)."""
    where = where or f"--intrinsics {source}"
    checked = {k: _number(values[k], k, where) for k in ("fx", "fy", "cx", "cy")}
    fx, fy = checked["fx"], checked["fy"]
    if not (fx > 0 and fy > 0):
        raise _refuse(where, f"fx {fx:g}, fy {fy:g}: focal lengths must be > 0 px")
    if fx < MIN_FOCAL_PX or fy < MIN_FOCAL_PX:
        raise _refuse(
            where,
            f"fx {fx:g}, fy {fy:g}: focal lengths below {MIN_FOCAL_PX:g} px are no camera's "
            "(a field of view of nearly 180 degrees); give them in pixels of these images",
        )
    if fx > MAX_FOCAL_PX or fy > MAX_FOCAL_PX:
        raise _refuse(
            where,
            f"fx {fx:g}, fy {fy:g}: focal lengths above {MAX_FOCAL_PX:g} px are no camera's "
            "(a field of view of a fraction of a degree); give them in pixels of these images",
        )
    for key in ("width", "height"):
        if values.get(key) is not None:
            size = _number(values[key], key, where)
            if size != int(size) or size < 1:
                raise _refuse(where, f"{key} is {size:g}; expected a whole number of pixels >= 1")
            checked[key] = int(size)
    return Intrinsics(checked, source, format, depth_scale, origin)


def _size(data: Mapping[str, Any]) -> dict[str, Any]:
    size: dict[str, Any] = {}
    for name, keys in (("width", WIDTH_KEYS), ("height", HEIGHT_KEYS)):
        for key in keys:
            if data.get(key) is not None:
                size[name] = data[key]
                break
    return size


def _matrix(value: Any, field: str, where: str, column_major: bool = False) -> np.ndarray:
    """A 3x3 camera matrix from nested rows, nine numbers or ``{rows, cols, data}``."""
    if isinstance(value, Mapping):  # camera_calibration's and OpenCV's YAML
        if "data" not in value:
            raise _refuse(where, f"{field} has no 'data' (expected rows, cols, data)")
        rows, cols = value.get("rows", 3), value.get("cols", 3)
        if (rows, cols) != (3, 3):
            raise _refuse(where, f"{field} is {rows}x{cols}; expected a 3x3 camera matrix")
        value = value["data"]
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise _refuse(where, f"{field} is not a list of numbers; expected a 3x3 camera matrix")
    if value and all(isinstance(r, (list, tuple)) for r in value):
        if len(value) != 3 or any(len(r) != 3 for r in value):
            shape = [len(r) for r in value]
            raise _refuse(where, f"{field} has rows of {shape} numbers; expected 3x3")
        flat = [v for row in value for v in row]
    else:
        flat = list(value)
    if len(flat) != 9:
        raise _refuse(where, f"{field} has {len(flat)} numbers; expected a 3x3 camera matrix (9)")
    numbers = [_number(v, f"{field}[{i}]", where) for i, v in enumerate(flat)]
    matrix = np.array(numbers, dtype=np.float64).reshape(3, 3, order="F" if column_major else "C")
    if not (matrix[1, 0] == 0 and matrix[2, 0] == 0 and matrix[2, 1] == 0 and matrix[2, 2] == 1):
        order = "column-major (Open3D)" if column_major else "row-major"
        raise _refuse(
            where,
            f"{field} read {order} is not a camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]]: "
            f"its last row is {matrix[2].tolist()}",
        )
    return matrix


def _from_matrix(
    matrix: np.ndarray, size: dict[str, Any], path: Path, format: str, where: str, **kw: Any
) -> Intrinsics:
    values = {"fx": matrix[0, 0], "fy": matrix[1, 1], "cx": matrix[0, 2], "cy": matrix[1, 2]}
    return intrinsics_from_values(values | size, path, format, where, **kw)


def _from_mapping(data: Mapping[str, Any], path: Path, where: str) -> Intrinsics | None:
    """The intrinsics of a parsed JSON/YAML mapping in any format it matches, else ``None``."""
    size = _size(data)
    if "intrinsic_matrix" in data and "width" in data and "height" in data:
        flat = data["intrinsic_matrix"]
        if isinstance(flat, list) and len(flat) == 9:  # Open3D: nine numbers, column-major
            matrix = _matrix(flat, "intrinsic_matrix", where, column_major=True)
            return _from_matrix(matrix, size, path, FORMATS[4], where)
    for key in MATRIX_KEYS:
        if key in data:
            matrix = _matrix(data[key], key, where)
            ros = key in ("K", "k") or "camera_name" in data or "distortion_model" in data
            format = FORMATS[3] if ros else FORMATS[2]
            return _from_matrix(matrix, size, path, format, where)
    if all(k in data for k in ("fx", "fy", "ppx", "ppy")):
        values = {"fx": data["fx"], "fy": data["fy"], "cx": data["ppx"], "cy": data["ppy"]}
        return intrinsics_from_values(values | size, path, FORMATS[1], where)
    if any(k in data for k in ("fx", "fy", "cx", "cy")):
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in data]
        if missing:
            raise _refuse(
                where, f"needs numbers fx, fy, cx, cy (pixels); missing {', '.join(missing)}"
            )
        return intrinsics_from_values({**data, **size}, path, FORMATS[0], where)
    return None


def _read_mat(path: Path, where: str) -> Intrinsics:
    try:
        from scipy.io import loadmat
    except ImportError:
        raise _refuse(where, "reading a .mat file needs scipy (pip install scipy)") from None
    try:
        data = loadmat(str(path))
    except Exception as error:  # scipy raises ValueError, TypeError, MatReadError, ...
        raise _refuse(where, f"not a readable MATLAB file ({type(error).__name__})") from None
    if "intrinsic_matrix" not in data:
        names = ", ".join(k for k in data if not k.startswith("__")) or "none"
        raise _refuse(where, f"no intrinsic_matrix in this .mat file (variables: {names})")
    matrix = _matrix(np.asarray(data["intrinsic_matrix"]), "intrinsic_matrix", where)
    depth_scale = None
    if "factor_depth" in data:
        factor = _number(np.asarray(data["factor_depth"]).reshape(-1)[0], "factor_depth", where)
        if not factor > 0:
            raise _refuse(where, f"factor_depth is {factor:g}; expected depth units per metre > 0")
        depth_scale = 1.0 / factor
    return _from_matrix(matrix, {}, path, FORMATS[5], where, depth_scale=depth_scale)


def _read_npy(path: Path, where: str) -> Intrinsics:
    """A 3x3 camera matrix saved with ``np.save`` (GraspNet's per-scene ``camK.npy``)."""
    try:
        matrix = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as error:
        raise _refuse(where, f"not a readable NPY array ({error})") from None
    if matrix.shape != (3, 3) or not np.issubdtype(matrix.dtype, np.number):
        raise _refuse(where, f"an array of {matrix.dtype} {matrix.shape}; expected a 3x3 K")
    return _from_matrix(_matrix(matrix, "K", where), {}, path, FORMATS[6], where)


def _parse_text(text: str, where: str) -> Any:
    """JSON, or YAML (OpenCV's ``%YAML:1.0`` header and ``!!opencv-matrix`` tags included)."""
    stripped = text.lstrip()
    if stripped.startswith(("{", "[")):
        try:
            return json.loads(text)
        except json.JSONDecodeError as error:
            raise _refuse(where, f"not valid JSON ({error})") from None
        except RecursionError:
            raise _refuse(where, "JSON nested too deeply to be intrinsics") from None
    import yaml

    class Loader(yaml.SafeLoader):
        """Safe YAML that reads OpenCV's ``!!opencv-matrix`` as a mapping."""

    Loader.add_constructor(
        "tag:yaml.org,2002:opencv-matrix", lambda loader, node: loader.construct_mapping(node)
    )
    if stripped.startswith("%YAML:"):  # OpenCV writes a directive PyYAML does not know
        text = stripped.split("\n", 1)[1] if "\n" in stripped else ""
    try:
        return yaml.load(text, Loader=Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise _refuse(where, f"not valid JSON or YAML ({first})") from None
    except RecursionError:
        raise _refuse(where, "YAML nested too deeply to be intrinsics") from None


def read_intrinsics(path: Path, where: str | None = None) -> Intrinsics:
    """The intrinsics in the file ``path`` in any format of :data:`FORMATS` (module docstring;
    other keys are ignored). Anything else (unreadable, binary, in none of the formats, a
    boolean or non-finite number, a focal length below 1 px) is one
    :class:`~pegg.inference.errors.IntrinsicsError` naming the file and the field; ``where``
    names the file in messages (default ``--intrinsics PATH``; e.g. a file found beside the
    frames), then in :meth:`Intrinsics.describe`."""
    path = Path(path)
    found = _read_file(path, where or f"--intrinsics {path}")
    return found if where is None else replace(found, origin=f"{where} ({found.format})")


def _read_file(path: Path, where: str) -> Intrinsics:
    try:
        if path.stat().st_size > MAX_INTRINSICS_BYTES:
            raise _refuse(where, f"{path.stat().st_size} bytes; an intrinsics file is a few kB")
        raw = path.read_bytes()
    except OSError as error:
        raise _refuse(where, f"cannot read the file ({error.strerror or error})") from None
    if path.suffix.lower() == ".mat" or raw.startswith(b"MATLAB"):
        return _read_mat(path, where)
    if path.suffix.lower() == ".npy":
        return _read_npy(path, where)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = ""
    if not text.strip() or "\x00" in text:
        kind = "an empty file" if not raw.strip() else "a binary file"
        raise _refuse(where, f"{kind}, not intrinsics; formats read: {'; '.join(FORMATS)}")
    data = _parse_text(text, where)
    found = _from_mapping(data, path, where) if isinstance(data, Mapping) else None
    if found is None and isinstance(data, Mapping):  # per-stream exports: {"color": {...}}
        nested = [data[k] for k in NESTED_KEYS if isinstance(data.get(k), Mapping)]
        found = _from_mapping(nested[0], path, where) if nested else None
    if found is None:
        raise _refuse(where, f"intrinsics in none of the formats read: {'; '.join(FORMATS)}")
    return found


def intrinsics_from_message(message: Any, where: str = "CameraInfo") -> Intrinsics:
    """The intrinsics of a ROS ``sensor_msgs/CameraInfo`` message (ROS 1 ``K`` or ROS 2 ``k``:
    nine numbers row-major; ``width``, ``height``), e.g. a ``rosbags`` message."""
    matrix_field = "k" if hasattr(message, "k") else "K"
    if not hasattr(message, matrix_field):
        raise _refuse(where, "not a CameraInfo message (no K/k field)")
    values = np.asarray(getattr(message, matrix_field), dtype=np.float64)
    if values.size == 9 and not values.any():
        raise _refuse(
            where, "an uncalibrated camera (K all zero); calibrate it or give --intrinsics"
        )
    matrix = _matrix(values, matrix_field, where)
    size = {"width": int(message.width), "height": int(message.height)}
    return _from_matrix(matrix, size, Path(where), "ROS CameraInfo message", where, origin=where)
