"""Writers for the Jacquard and Cornell on-disk layouts, and the generator's manifest.

Jacquard: ``ROOT/part_PP/sceneNNNNNN/0_sceneNNNNNN_{RGB.png, perfect_depth.tiff,
stereo_depth.tiff, mask.png, grasps.txt}``; grasp lines ``x;y;theta;w;h`` = centre column, centre
row, angle in degrees with Jacquard's flipped sign (``theta = -image angle``), opening, jaw size.

Cornell: ``ROOT/NN/pcdXXXX{r.png, .txt, cpos.txt, cneg.txt}`` with sample numbers from 0100 and
``NN = number // 100``, plus an empty ``ROOT/backgrounds/``; rectangles are 4 lines ``col row``;
the point cloud is PCD v0.7 ASCII ``x y z rgb index`` in millimetres (camera frame, so the norm
of a point is its range to the camera centre) with ``index = row * 640 + col``.

Both roots get ``camera.json`` (intrinsics and conventions, written last, so its presence means
the dataset is complete) and ``pegg_synth.json`` (the manifest: parameters, every file the
generator writes and the files derived from them by the project's loaders, such as Cornell's
``pcdXXXXd.tiff`` depth cache; ``overwrite`` deletes only those).
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from pegg import atomic
from pegg.data.jacquard import format_jacquard_grasps
from pegg.data.manifest import CAMERA_FILE, SYNTH_MANIFEST
from pegg.data.manifest import read_manifest as read_manifest  # re-exported for the generator
from pegg.data.synthetic.options import FORMATS
from pegg.geometry import Grasps
from pegg.gripper import Gripper
from pegg.labeller import GraspLabels
from pegg.world import RenderCamera, RenderedScene

CORNELL_FIRST = 100
CORNELL_LAST = 9999
JACQUARD_PART = 1000  # scenes per part folder

_JACQUARD_SUFFIXES = (
    "RGB.png",
    "perfect_depth.tiff",
    "stereo_depth.tiff",
    "mask.png",
    "grasps.txt",
)
_CORNELL_SUFFIXES = ("r.png", ".txt", "cpos.txt", "cneg.txt")
_GENERATED = (
    re.compile(
        r"part_\d{2,}/scene\d{6,}/0_scene\d{6,}_(RGB\.png|perfect_depth\.tiff|"
        r"stereo_depth\.tiff|mask\.png|grasps\.txt)"
    ),
    re.compile(r"\d{2}/pcd\d{4}(r\.png|\.txt|cpos\.txt|cneg\.txt|d\.tiff)"),
    re.compile(re.escape(CAMERA_FILE)),
)
_LAYOUT_GLOBS = {
    "jacquard": "*/*/*_grasps.txt",
    "cornell": "[0-9][0-9]/pcd[0-9][0-9][0-9][0-9]cpos.txt",
}


def format_number(value: float) -> str:
    """A plain decimal with up to 3 decimals and at least one (``12.5``, ``-30.0``, ``0.125``)."""
    text = f"{value:.3f}".rstrip("0")
    text = text + "0" if text.endswith(".") else text
    return "0.0" if text == "-0.0" else text


def jacquard_dataset_lines(grasps: Grasps) -> list[str]:
    """The lines of a generated dataset's ``grasps.txt``: ``x;y;theta;w;h`` of image grasps
    (centre (row, col) px, angle rad) in :func:`format_number`'s plain decimals."""
    return format_jacquard_grasps(
        grasps.centres, grasps.angles, grasps.openings, grasps.jaws, number=format_number
    )


def cornell_lines(grasps: Grasps) -> list[str]:
    """4 ``col row`` lines per rectangle (corners of :func:`pegg.geometry.grasps_to_rectangles`)."""
    return [
        f"{format_number(float(col))} {format_number(float(row))}"
        for rect in grasps.rectangles()
        for row, col in rect
    ]


def _write_lines(path: Path, lines: list[str]) -> None:
    path.write_text("".join(line + "\n" for line in lines))


def _write_png(path: Path, rgb: np.ndarray) -> None:
    image = rgb[..., ::-1] if rgb.ndim == 3 else rgb
    if not cv2.imwrite(str(path), np.ascontiguousarray(image)):
        raise OSError(f"could not write {path}")


def _write_tiff(path: Path, depth: np.ndarray) -> None:
    if not cv2.imwrite(str(path), depth.astype(np.float32)):
        raise OSError(f"could not write {path}")


def pack_rgb(rgb: np.ndarray) -> np.ndarray:
    """PCL's packed colour: ``0x00RRGGBB`` as uint32 bits reinterpreted as float32."""
    rgb = rgb.astype(np.uint32)
    packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    return packed.astype(np.uint32).view(np.float32)


def pcd_text(depth: np.ndarray, rgb: np.ndarray, camera: RenderCamera) -> str:
    """PCD v0.7 ASCII point cloud of the valid pixels (``depth > 0``) of z-depth ``depth`` (metres):
    camera-frame points in millimetres, packed colour, ``index = row * width + col``."""
    rows, cols = np.nonzero(depth > 0)
    x, y, z = camera.pinhole.back_project(
        rows, cols, depth[rows, cols].astype(np.float64) * 1000.0
    ).T
    colour = pack_rgb(rgb[rows, cols]).astype(np.float64)
    index = rows * depth.shape[1] + cols
    n = int(rows.size)
    header = (
        "# .PCD v.7 - Point Cloud Data file format\n"
        "VERSION .7\n"
        "FIELDS x y z rgb index\n"
        "SIZE 4 4 4 4 4\n"
        "TYPE F F F F U\n"
        "COUNT 1 1 1 1 1\n"
        f"WIDTH {n}\n"
        "HEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\n"
        f"POINTS {n}\n"
        "DATA ascii\n"
    )
    values = np.column_stack([x, y, z, colour, index.astype(np.float64)]).ravel().tolist()
    return header + ("%.7g %.7g %.7g %.9g %d\n" * n) % tuple(values)


class JacquardWriter:
    """Writes scenes in the Jacquard layout (images ``size x size``)."""

    fmt = "jacquard"

    def __init__(self, root: Path, camera: RenderCamera) -> None:
        self.root, self.camera = Path(root), camera

    @staticmethod
    def scene_dir(index: int) -> str:
        return f"part_{index // JACQUARD_PART:02d}/scene{index:06d}"

    def scene_files(self, index: int) -> list[str]:
        d = self.scene_dir(index)
        return [f"{d}/0_scene{index:06d}_{suffix}" for suffix in _JACQUARD_SUFFIXES]

    def derived_files(self, index: int) -> list[str]:
        return []

    def scene_dirs(self, scenes: int) -> list[str]:
        parts = sorted({self.scene_dir(i).split("/")[0] for i in range(scenes)})
        return parts + [self.scene_dir(i) for i in range(scenes)]

    def write(
        self, index: int, scene: RenderedScene, stereo: np.ndarray, labels: GraspLabels
    ) -> None:
        rgb, depth, stereo_path, mask, grasps = (self.root / f for f in self.scene_files(index))
        rgb.parent.mkdir(parents=True, exist_ok=True)
        _write_png(rgb, scene.rgb)
        _write_tiff(depth, scene.depth)
        _write_tiff(stereo_path, stereo)
        _write_png(mask, np.where(scene.labels > 0, 255, 0).astype(np.uint8))
        _write_lines(grasps, jacquard_dataset_lines(labels.positives))


class CornellWriter:
    """Writes scenes in the Cornell layout (640x480, sample numbers from 0100)."""

    fmt = "cornell"
    max_scenes = CORNELL_LAST - CORNELL_FIRST + 1

    def __init__(self, root: Path, camera: RenderCamera) -> None:
        self.root, self.camera = Path(root), camera

    @staticmethod
    def _number(index: int) -> int:
        return CORNELL_FIRST + index

    def scene_files(self, index: int) -> list[str]:
        n = self._number(index)
        return [f"{n // 100:02d}/pcd{n:04d}{suffix}" for suffix in _CORNELL_SUFFIXES]

    def derived_files(self, index: int) -> list[str]:
        """Files the Cornell loader derives beside ours (the depth image cache)."""
        n = self._number(index)
        return [f"{n // 100:02d}/pcd{n:04d}d.tiff"]

    def scene_dirs(self, scenes: int) -> list[str]:
        folders = sorted({f"{self._number(i) // 100:02d}" for i in range(scenes)})
        return ["backgrounds"] + folders

    def write(
        self, index: int, scene: RenderedScene, stereo: np.ndarray, labels: GraspLabels
    ) -> None:
        rgb, cloud, cpos, cneg = (self.root / f for f in self.scene_files(index))
        rgb.parent.mkdir(parents=True, exist_ok=True)
        (self.root / "backgrounds").mkdir(exist_ok=True)
        _write_png(rgb, scene.rgb)
        cloud.write_text(pcd_text(stereo, scene.rgb, self.camera))
        _write_lines(cpos, cornell_lines(labels.positives))
        _write_lines(cneg, cornell_lines(labels.negatives))


def make_writer(fmt: str, root: Path, camera: RenderCamera) -> JacquardWriter | CornellWriter:
    if fmt == "jacquard":
        return JacquardWriter(root, camera)
    if fmt == "cornell":
        return CornellWriter(root, camera)
    raise ValueError(f"format must be one of {FORMATS}; got {fmt!r}")


def camera_record(fmt: str, camera: RenderCamera, gripper: Gripper) -> dict:
    """The contents of ``camera.json``: the intrinsics, the render camera's field of view,
    height and clipping planes, the conventions needed to read depth and point clouds, and the
    gripper the labels were made for."""
    record = {
        **camera.pinhole.to_json(),
        "fov_y_deg": camera.fov_y_deg,
        "height_m": camera.height_m,
        "near_m": camera.near_m,
        "far_m": camera.far_m,
        "camera_height_m": camera.height_m,
        "depth_units": "metres",
        "depth_kind": "z-depth along the optical axis; the table plane lies at camera_height_m",
        "pixel_convention": "pixel centres at integer (col, row), as for cx and cy",
        "camera_frame": "x right (+col), y down (+row), z forward into the table",
        "gripper": gripper.to_json(),
        "stereo_depth_holes": 0.0,
    }
    if fmt == "cornell":
        record["point_cloud"] = "camera frame, millimetres; holes of the stereo depth are omitted"
    return record


def write_manifest(root: Path, manifest: dict) -> None:
    atomic.write_json(Path(root) / SYNTH_MANIFEST, manifest, indent=2)


def layout_files(root: Path, fmt: str) -> list[str]:
    """Grasp files (relative paths) of the real ``fmt`` layout found in ``root``."""
    root = Path(root)
    return sorted(p.relative_to(root).as_posix() for p in root.glob(_LAYOUT_GLOBS[fmt]))


def _is_generated(relative: str) -> bool:
    return any(pattern.fullmatch(relative) for pattern in _GENERATED)


def remove_generated(root: Path, manifest: dict) -> int:
    """Delete the files (and then empty folders) listed in ``manifest`` (``files`` and
    ``derived``); return the file count. Only paths inside ``root`` that follow the generator's
    own naming are touched.
    """
    root = Path(root).resolve()
    listed = manifest.get("files", []) + manifest.get("derived", [])
    for relative in listed:
        if not _is_generated(relative) or root not in (root / relative).resolve().parents:
            raise ValueError(
                f"{root / SYNTH_MANIFEST}: 'files' lists {relative!r}, not a generated file"
            )
    removed = 0
    for relative in listed:
        path = root / relative
        if path.is_file():
            path.unlink()
            removed += 1
    for relative in sorted(manifest.get("dirs", []), key=lambda d: -d.count("/")):
        path = (root / relative).resolve()
        if root in path.parents and path.is_dir() and not any(path.iterdir()):
            path.rmdir()
    (root / SYNTH_MANIFEST).unlink(missing_ok=True)
    return removed
