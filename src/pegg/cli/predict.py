"""``pegg-predict``: grasps on your own RGB-D images with a trained or exported network.

Examples::

    pegg-predict best.ckpt scene.png --out predictions            # scene.png + scene_depth.tiff
    pegg-predict pretrained:sim_pegg_rgbd color.png --depth depth.png --depth-scale 0.001 \\
        --intrinsics intrinsics.json --top-k 5 --max-opening 8cm --out predictions

Each ``INPUT`` is a colour image, a depth file or a folder of them; pairs are matched by name
(``NAME.png`` / ``.jpg`` with ``NAME_depth.tiff`` / ``.tif`` / ``.npy`` / ``.png``, and a
RealSense-style ``color.png`` with ``depth.png``; see :mod:`pegg.inference.images` for the
units), or given with one ``--depth FILE`` per colour image. With ``--intrinsics`` (a JSON with
``fx``, ``fy``, ``cx``, ``cy`` in pixels of these images and optionally ``width``, ``height``,
e.g. the synthetic data's ``camera.json``) the frame is resampled to the network's training
scale and searched in tiles (``--roi x,y,w,h``, ``--workspace-mask FILE`` limit the search),
and grasps get their camera-frame position and opening in metres; without, the largest centred
square is used and a warning says what is lost. Writes into ``--out``: ``NAME.json`` (the
grasps, best first, and how they were found), ``NAME.png`` (the grasps with their ranks, the
tiles and region, a legend) per frame and ``grasps.csv`` (every grasp of every frame). The work
is :func:`pegg.inference.predictions.predict_files`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pegg.errors import one_line_errors
from pegg.inference.options import BACKENDS, DEPTH_INPUTS, PRECISION_CHOICES

if TYPE_CHECKING:
    from pegg.inference.grasp_records import MaxOpening


def max_opening(text: str) -> MaxOpening:
    """``--max-opening``: :func:`~pegg.inference.grasp_records.parse_max_opening` for argparse."""
    from pegg.inference.grasp_records import parse_max_opening

    try:
        return parse_max_opening(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def roi(text: str) -> tuple[int, int, int, int]:
    """``--roi x,y,w,h``: four integers (pixels: column, row, width, height)."""
    parts = text.split(",")
    try:
        values = tuple(int(v) for v in parts)
    except ValueError:
        values = ()
    if len(values) != 4:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected x,y,w,h in pixels, e.g. 100,50,640,480"
        )
    return values[0], values[1], values[2], values[3]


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
    parser.add_argument(
        "--depth",
        type=Path,
        action="append",
        default=[],
        help="the depth file of a colour input, whatever its name (once per colour input)",
    )
    parser.add_argument(
        "--intrinsics",
        type=Path,
        help="camera intrinsics JSON (fx, fy, cx, cy [, width, height] in pixels): grasps at the "
        "network's training scale, in metres",
    )
    parser.add_argument(
        "--roi", type=roi, default=None, help="search only x,y,w,h (pixels; needs --intrinsics)"
    )
    parser.add_argument(
        "--workspace-mask",
        type=Path,
        default=None,
        help="an image of the frame's size: search only its nonzero pixels (needs --intrinsics)",
    )
    parser.add_argument(
        "--depth-input",
        choices=DEPTH_INPUTS,
        default="depth",
        help="the network's depth channel: z-depth (as trained) or height above the fitted "
        "plane (needs --intrinsics)",
    )
    parser.add_argument(
        "--scale",
        type=float,
        default=None,
        help="metres per network-input pixel the network was trained at (default: its record)",
    )
    parser.add_argument("--top-k", type=int, default=5, help="grasps per image (default 5)")
    parser.add_argument(
        "--max-opening",
        type=max_opening,
        default=None,
        help="the gripper's largest opening, with a unit: 0.08m, 8cm, 80mm (need --intrinsics) "
        "or 120px; wider grasps are skipped",
    )
    parser.add_argument(
        "--no-jaw-check",
        dest="jaw_check",
        action="store_false",
        help="keep the network's openings: no widening until both fingers clear the object in "
        "the depth, no dropping of grasps with no room for a finger (with --intrinsics)",
    )
    parser.add_argument(
        "--no-checks",
        dest="checks",
        action="store_false",
        help="rank without the executability checks (finger footprints, palm, antipodal "
        "contacts, clearance; with --intrinsics)",
    )
    parser.add_argument(
        "--threshold", type=float, default=0.2, help="lowest peak quality (default 0.2)"
    )
    parser.add_argument(
        "--min-distance",
        type=int,
        default=20,
        help="pixels of the network input between peaks and from the border (default 20; the "
        "metric path spaces grasps by the jaw width, 20 mm, per object)",
    )
    parser.add_argument("--backend", choices=BACKENDS, default=None)
    parser.add_argument(
        "--precision",
        choices=PRECISION_CHOICES,
        default="auto",
        help="auto (default): bf16 where the CPU computes bf16 natively, else fp32 (an int8 "
        "export: int8)",
    )
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads of the runtime")
    parser.add_argument(
        "--max-megapixels",
        type=float,
        default=None,
        help="the largest frame and resampled frame taken (default 64; about 20 bytes a pixel)",
    )
    parser.add_argument("--force", action="store_true", help="replace existing outputs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    """Bad input ends with one line naming the file or flag, ``pegg: <kind>: ...``, status 2."""
    settings = vars(build_parser().parse_args(argv))
    from pegg.inference.limits import set_max_megapixels
    from pegg.inference.predictions import PredictionRequest, predict_files

    quiet = settings.pop("quiet")
    megapixels = settings.pop("max_megapixels")
    if megapixels is not None:
        set_max_megapixels(megapixels)
    summary = predict_files(PredictionRequest(**settings), progress=not quiet)
    for note in summary.notes:
        print(f"pegg: {note}", file=sys.stderr)
    print(
        f"{summary.frames} image(s), {summary.grasps} grasp(s) -> {summary.out} (NAME.json, "
        "NAME.png, grasps.csv)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
