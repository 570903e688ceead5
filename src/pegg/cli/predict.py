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

``pegg-predict --show-card MODEL`` prints the network card of ``MODEL`` (a checkpoint,
``pretrained:<name>`` or an export: :mod:`pegg.card`) as JSON and does nothing else.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pegg.cli.arguments import CommandParser
from pegg.detection import MIN_DISTANCE_PX, THRESHOLD, TOP_K
from pegg.errors import one_line_errors
from pegg.inference.grasp_records import MaxOpening, parse_max_opening
from pegg.inference.metric import DEPTH_INPUTS
from pegg.inference.predictions import PredictionRequest, predict_files
from pegg.inference.runtimes import BACKENDS, PRECISIONS


def max_opening(text: str) -> MaxOpening:
    """``--max-opening``: :func:`~pegg.inference.grasp_records.parse_max_opening` for argparse."""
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


def build_parser() -> CommandParser:
    parser = CommandParser(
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
    parser.add_argument(
        "--top-k", type=int, default=TOP_K, help=f"grasps per image (default {TOP_K})"
    )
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
        "--threshold",
        type=float,
        default=THRESHOLD,
        help=f"lowest peak quality (default {THRESHOLD})",
    )
    parser.add_argument(
        "--min-distance",
        type=int,
        default=MIN_DISTANCE_PX,
        help="pixels of the network input between peaks and from the border (default "
        f"{MIN_DISTANCE_PX})",
    )
    parser.add_argument("--backend", choices=BACKENDS, default=None)
    parser.add_argument("--precision", choices=PRECISIONS, default=None)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads of the runtime")
    parser.add_argument("--force", action="store_true", help="replace existing outputs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--show-card",
        metavar="MODEL",
        help="print the network card of MODEL (JSON) and exit; alone, without inputs",
    )
    return parser


def show_card(argv: list[str]) -> int:
    """``pegg-predict --show-card MODEL``: print the card of ``MODEL`` as JSON."""
    parser = CommandParser(prog="pegg-predict --show-card", description="Print a network's card.")
    parser.add_argument("--show-card", dest="model", required=True, metavar="MODEL")
    from pegg.inference.cards import read_network_card

    card = read_network_card(parser.parse_args(argv).model, key="MODEL")
    print(json.dumps(card.to_json(), indent=2))
    return 0


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    """Bad input ends with one line naming the file or flag, ``pegg: <kind>: ...``, status 2."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--show-card" in argv:
        return show_card(argv)
    settings = vars(build_parser().parse_args(argv))
    quiet = settings.pop("quiet")
    settings.pop("show_card")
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
