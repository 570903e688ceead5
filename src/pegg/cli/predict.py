"""``pegg-predict``: grasps on your own RGB-D images with a trained or exported network.

Examples::

    pegg-predict best.ckpt scene.png --out predictions            # scene.png + scene_depth.tiff
    pegg-predict exports/ov images/ --depth-scale 0.001 --intrinsics camera.json --top-k 5 \\
        --max-opening 8cm --out predictions

Each ``INPUT`` is a colour image, a depth file or a folder of them; pairs are matched by name
(``NAME.png`` / ``.jpg`` with ``NAME_depth.tiff`` / ``.tif`` / ``.npy`` / ``.png``; see
:mod:`pegg.inference.images` for the units). Writes into ``--out``: ``NAME.json`` (the grasps,
best first, and how they were found), ``NAME.png`` (the image with its grasps) per frame and
``grasps.csv`` (every grasp of every frame). With ``--intrinsics`` (a JSON with ``fx``, ``fy``,
``cx``, ``cy`` in pixels of these images, e.g. the synthetic data's ``camera.json``) grasps also
get their camera-frame position and their opening and jaw size in metres. Every input is read
and checked before anything is written, and the files appear together.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pegg.camera import PinholeCamera
from pegg.control.transforms import robust_depth
from pegg.errors import one_line_errors
from pegg.geometry import Grasps
from pegg.inference.errors import InputError
from pegg.inference.files import staged_folder
from pegg.inference.images import ImagePair, find_pairs, read_pair
from pegg.inference.predictor import GraspPredictor
from pegg.inference.runtimes import BACKENDS, PRECISIONS
from pegg.viz import draw_grasps, save_png

CSV_FIELDS = [
    "image",
    "rank",
    "row",
    "col",
    "angle_deg",
    "opening_px",
    "jaw_px",
    "quality",
    "depth_m",
    "x_m",
    "y_m",
    "z_m",
    "opening_m",
    "jaw_m",
]
_LENGTH = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*(px|mm|cm|m)\s*$")
_METRES = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
DETECT_MANY = 100  # peaks considered before --max-opening keeps the --top-k that fit


@dataclass(frozen=True)
class MaxOpening:
    """The user's gripper limit: ``value`` in pixels (``metric=False``) or metres."""

    value: float
    metric: bool

    def describe(self) -> str:
        return f"{self.value:g} m" if self.metric else f"{self.value:g} px"


def parse_max_opening(text: str) -> MaxOpening:
    """``120px``, ``80mm``, ``8cm`` or ``0.08m`` (a unit is required)."""
    match = _LENGTH.match(text)
    if not match:
        raise argparse.ArgumentTypeError(
            f"{text!r}: give a length with its unit, e.g. 0.08m, 8cm, 80mm or 120px"
        )
    value, unit = float(match[1]), match[2]
    return MaxOpening(value * _METRES[unit], True) if unit in _METRES else MaxOpening(value, False)


def read_intrinsics(path: Path) -> dict[str, float]:
    """Pinhole intrinsics from a JSON file: ``fx``, ``fy``, ``cx``, ``cy`` (pixels) and, if it
    states them, the image ``width`` and ``height`` (other keys are ignored)."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"--intrinsics {path}: not a readable JSON file ({error})") from error
    if not isinstance(data, dict):
        raise InputError(f"--intrinsics {path}: expected a JSON object with fx, fy, cx, cy")
    missing = [k for k in ("fx", "fy", "cx", "cy") if not isinstance(data.get(k), (int, float))]
    if missing:
        raise InputError(
            f"--intrinsics {path}: needs numbers fx, fy, cx, cy (pixels); missing "
            f"{', '.join(missing)}"
        )
    return {k: data[k] for k in ("fx", "fy", "cx", "cy", "width", "height") if k in data}


def camera_from_intrinsics(
    intrinsics: dict[str, float], shape: tuple[int, int], image: Path, source: Path
) -> PinholeCamera:
    """The camera of an image of ``shape`` (H, W); the intrinsics' size must be the image's."""
    height, width = int(shape[0]), int(shape[1])
    stated = (intrinsics.get("height", height), intrinsics.get("width", width))
    if tuple(int(v) for v in stated) != (height, width):
        raise InputError(
            f"{image}: image is {width}x{height} but --intrinsics {source} describe "
            f"{int(stated[1])}x{int(stated[0])}"
        )
    values = {k: float(intrinsics[k]) for k in ("fx", "fy", "cx", "cy")}
    return PinholeCamera(width=width, height=height, **values)


def grasp_rows(
    grasps: Grasps, depth: np.ndarray | None, camera: PinholeCamera | None
) -> list[dict[str, Any]]:
    """One record per grasp (image pixels; metres where ``camera`` and ``depth`` are given:
    the median depth of a 5 x 5 window at the centre, as the controller takes it)."""
    rows = []
    for i in range(len(grasps)):
        row, col = (float(v) for v in grasps.centers[i])
        opening, jaw = float(grasps.openings[i]), float(grasps.jaws[i])
        record: dict[str, Any] = {
            "rank": i + 1,
            "row": row,
            "col": col,
            "angle_rad": float(grasps.angles[i]),
            "angle_deg": math.degrees(float(grasps.angles[i])),
            "opening_px": opening,
            "jaw_px": jaw,
            "quality": float(grasps.quality[i]),
        }
        if camera is not None and depth is not None:
            z = robust_depth(depth, row, col)
            x, y, z = (float(v) for v in camera.back_project(row, col, z))
            record |= {
                "depth_m": z,
                "x_m": x,
                "y_m": y,
                "z_m": z,
                "opening_m": opening * z / camera.fx,
                "jaw_m": jaw * z / camera.fx,
            }
        rows.append(record)
    return rows


def keep_fitting(rows: list[dict], limit: MaxOpening | None, top_k: int) -> list[dict]:
    """The first ``top_k`` records whose opening is within ``limit`` (ranks renumbered)."""
    key = "opening_m" if limit is not None and limit.metric else "opening_px"
    kept = [r for r in rows if limit is None or r[key] <= limit.value][:top_k]
    return [r | {"rank": i + 1} for i, r in enumerate(kept)]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pegg-predict",
        description="Detect grasps on your own RGB-D images (JSON, CSV and a picture each).",
    )
    parser.add_argument("model", help="a GraspModule checkpoint or an exported model (pegg-export)")
    parser.add_argument("inputs", nargs="+", type=Path, help="colour/depth files or folders")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--depth-scale",
        type=float,
        default=None,
        help="metres per depth unit (0.001 for millimetre PNGs); float TIFF/NPY are metres",
    )
    parser.add_argument("--intrinsics", type=Path, help="camera intrinsics JSON (fx, fy, cx, cy)")
    parser.add_argument("--top-k", type=int, default=5, help="grasps per image (default 5)")
    parser.add_argument(
        "--max-opening",
        type=parse_max_opening,
        default=None,
        help="the gripper's largest opening, with a unit: 0.08m, 8cm, 80mm (need --intrinsics) "
        "or 120px; wider grasps are skipped",
    )
    parser.add_argument(
        "--threshold", type=float, default=0.2, help="lowest peak quality (default 0.2)"
    )
    parser.add_argument(
        "--min-distance",
        type=int,
        default=20,
        help="pixels of the network input between peaks and from the border (default 20)",
    )
    parser.add_argument("--backend", choices=BACKENDS, default=None)
    parser.add_argument("--precision", choices=PRECISIONS, default=None)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads of the runtime")
    parser.add_argument("--force", action="store_true", help="replace existing outputs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _check_args(args: argparse.Namespace) -> None:
    if args.top_k < 1:
        raise InputError(f"--top-k {args.top_k}: expected at least 1")
    if args.max_opening is not None and args.max_opening.metric and args.intrinsics is None:
        raise InputError(
            f"--max-opening {args.max_opening.describe()}: a length in metres needs "
            "--intrinsics (or give it in px)"
        )


def _picture(rgb: np.ndarray | None, depth: np.ndarray | None, rows: list[dict]) -> np.ndarray:
    n = len(rows)
    grasps = Grasps(
        np.array([[r["row"], r["col"]] for r in rows], dtype=np.float64).reshape(n, 2),
        np.array([r["angle_rad"] for r in rows], dtype=np.float64),
        np.array([r["opening_px"] for r in rows], dtype=np.float64),
        np.array([r["jaw_px"] for r in rows], dtype=np.float64),
    )
    return draw_grasps(rgb if rgb is not None else depth, grasps)


def predict_files(args: argparse.Namespace) -> tuple[Path, int, int]:
    """Run ``pegg-predict``; returns the output folder, frames and grasps written."""
    _check_args(args)
    predictor = GraspPredictor(
        args.model,
        backend=args.backend,
        precision=args.precision,
        device=args.device,
        threads=args.threads,
        k=DETECT_MANY if args.max_opening is not None else args.top_k,
        min_distance=args.min_distance,
        threshold=args.threshold,
    )
    intrinsics = read_intrinsics(args.intrinsics) if args.intrinsics else None
    pairs = find_pairs(list(args.inputs), predictor.modality)
    names = [p.name for p in pairs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"two frames are both named {twice[0]!r}; outputs would collide")
    for pair in pairs:  # read and check every input before writing anything
        frame_camera(pair, intrinsics, args)
    outputs = [f"{n}{suffix}" for n in names for suffix in (".json", ".png")] + ["grasps.csv"]
    total = 0
    with staged_folder(args.out, outputs, args.force) as staging:
        table = []
        for pair in tqdm(pairs, desc="predicting", unit="image", disable=args.quiet):
            rgb, depth, camera = frame_camera(pair, intrinsics, args)
            result = predictor.predict(rgb, depth)
            rows = keep_fitting(
                grasp_rows(result.grasps, depth, camera), args.max_opening, args.top_k
            )
            total += len(rows)
            (staging / f"{pair.name}.json").write_text(
                json.dumps(frame_record(pair, predictor, result, camera, args, rows), indent=2)
                + "\n"
            )
            save_png(_picture(rgb, depth, rows), staging / f"{pair.name}.png")
            table += [
                {"image": pair.name, **{k: r.get(k, "") for k in CSV_FIELDS[1:]}} for r in rows
            ]
        with open(staging / "grasps.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            writer.writeheader()
            writer.writerows(table)
    return args.out, len(pairs), total


def frame_camera(
    pair: ImagePair, intrinsics: dict[str, float] | None, args: argparse.Namespace
) -> tuple[np.ndarray | None, np.ndarray | None, PinholeCamera | None]:
    """A frame's colour, depth (metres, holes filled) and camera (with ``--intrinsics``)."""
    rgb, depth = read_pair(pair, args.depth_scale)
    if intrinsics is None:
        return rgb, depth, None
    image = depth if depth is not None else rgb
    assert image is not None
    return (
        rgb,
        depth,
        camera_from_intrinsics(
            intrinsics, image.shape[:2], pair.depth or pair.rgb, args.intrinsics
        ),
    )


def frame_record(
    pair: ImagePair,
    predictor: GraspPredictor,
    result: Any,
    camera: PinholeCamera | None,
    args: argparse.Namespace,
    rows: list,
) -> dict[str, Any]:
    """The JSON of one frame."""
    crop = result.crop
    return {
        "image": pair.name,
        "rgb": str(pair.rgb) if pair.rgb else None,
        "depth": str(pair.depth) if pair.depth else None,
        "network": {
            "source": predictor.source,
            "model": predictor.model,
            "modality": predictor.modality,
            "input_size": predictor.input_size,
            "backend": predictor.backend,
            "precision": predictor.precision,
        },
        "crop": {"top": crop.top, "left": crop.left, "side": crop.side, "size": crop.size},
        "depth_scale": args.depth_scale,
        "intrinsics": None if camera is None else camera.to_json(),
        "max_opening": None if args.max_opening is None else args.max_opening.describe(),
        "units": "pixels of the image (row, col), radians/degrees anticlockwise on screen; "
        "metres in the camera frame (x right, y down, z forward) with intrinsics",
        "grasps": rows,
    }


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    """Bad input ends with one line naming the file or flag, ``pegg: <kind>: ...``, status 2."""
    out, frames, grasps = predict_files(build_parser().parse_args(argv))
    print(f"{frames} image(s), {grasps} grasp(s) -> {out} (NAME.json, NAME.png, grasps.csv)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
