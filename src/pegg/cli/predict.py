"""``pegg-predict``: grasps on your own RGB-D images with a trained or exported network.

Examples::

    pegg-predict best.ckpt scene.png --out predictions            # scene.png + scene_depth.tiff
    pegg-predict pretrained:sim_pegg_rgbd color.png --depth depth.png --depth-scale 0.001 \\
        --intrinsics intrinsics.json --top-k 5 --max-opening 8cm --out predictions

Each ``INPUT`` is a colour image, a depth file or a folder of them; pairs are matched by name
(``NAME.png`` with ``NAME_depth.png``, ``rgb_N.png`` with ``depth_N.png``, ``color.png`` with
``depth.png``, ``color/`` and ``depth/`` sub-folders; masks and metadata beside them are not
taken for images; see :mod:`pegg.inference.files.images` for the units), or given with one
``--depth FILE`` per colour image. With ``--intrinsics`` (any format of
:mod:`pegg.inference.files.intrinsics`: ``fx fy cx cy`` JSON, a 3x3 ``K``, RealSense's, a ROS
``camera_info.yaml``, Open3D's, GraspNet's ``meta.mat``) the frame is resampled to the
network's training scale and searched in tiles (``--roi x,y,w,h``, ``--workspace-mask FILE``
limit the search), and grasps get their camera-frame position and opening in metres; without,
the largest centred square is used and a warning says what is lost. Writes into ``--out``:
``NAME.json`` (the grasps, best first, and how they were found), ``NAME.png`` (the grasps
with their ranks, the tiles and region, a legend) per frame and ``grasps.csv`` (every grasp of
every frame), all at once after every input was checked
(:func:`pegg.inference.files.predictions.predict_files`).

Camera sources are streamed instead, each frame written as it is done
(:func:`pegg.streaming.predict_stream`): ``--bag FILE`` (a ROS 1 or ROS 2 bag; ``--colour-topic``,
``--depth-topic``, ``--info-topic`` where the bag has several), ``--realsense`` (a live camera),
and files given with ``--format graspnet`` (graspnetAPI's ``NAME.npy``) or ``--format poses``
(``poses.json``: ``PoseStamped``-shaped camera-frame grasp poses)::

    pegg-predict pretrained:real_pegg_rgbd --bag run.bag --format poses --backend openvino \
        --top-k 5 --max-opening 8cm --out grasps

``pegg-predict --show-card MODEL`` prints the network card of ``MODEL`` (a checkpoint,
``pretrained:<name>`` or an export: :mod:`pegg.card`) as JSON and does nothing else.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pegg.cli.arguments import CommandParser
from pegg.errors import one_line_errors
from pegg.inference.options import BACKENDS, DEPTH_INPUTS, PRECISION_CHOICES
from pegg.peaks import MIN_DISTANCE_PX, THRESHOLD, TOP_K

if TYPE_CHECKING:
    from pegg.inference.files.records import MaxOpening


def max_opening(text: str) -> MaxOpening:
    """``--max-opening``: :func:`~pegg.inference.files.records.parse_max_opening` for argparse."""
    from pegg.inference.files.records import parse_max_opening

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
    parser.add_argument(
        "inputs", nargs="*", type=Path, help="colour/depth files or folders (or a source below)"
    )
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
        "--sanity",
        choices=("off", "warn", "strict"),
        default="warn",
        help="input sanity rules per frame (depth scale, principal point, focal lengths, field "
        "of view, colour/depth alignment): one warning line each (default), an error, or off",
    )
    parser.add_argument(
        "--no-checks",
        dest="checks",
        action="store_false",
        help="rank without the executability checks (finger footprints, palm, antipodal "
        "contacts, clearance; with --intrinsics)",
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
        f"{MIN_DISTANCE_PX}; the metric path spaces grasps by the jaw width, 20 mm, per object)",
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
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="CPU threads of the onnxruntime/openvino runtime (default: its own; streamed with "
        "--workers, all cores but one)",
    )
    source = parser.add_argument_group("camera sources (instead of INPUT files; streamed)")
    source.add_argument("--bag", type=Path, help="a ROS 1 .bag file or ROS 2 bag folder")
    source.add_argument("--colour-topic", help="the bag's colour Image/CompressedImage topic")
    source.add_argument("--depth-topic", help="the bag's depth topic, registered to colour")
    source.add_argument("--info-topic", help="the colour camera's CameraInfo topic")
    source.add_argument(
        "--sync-tolerance",
        type=float,
        default=0.02,
        help="largest colour-depth time difference of a frame, seconds (default 0.02)",
    )
    source.add_argument(
        "--realsense", action="store_true", help="a live RealSense camera (pyrealsense2)"
    )
    source.add_argument(
        "--realsense-size",
        default="640x480",
        help="the RealSense streams' WIDTHxHEIGHT (default 640x480)",
    )
    source.add_argument("--frames", type=int, default=None, help="stop after N frames")
    source.add_argument(
        "--workers",
        type=int,
        default=None,
        help="frames predicted at once on threads while the next ones are read (default 2; "
        "0: one frame after another in one thread); the outputs are the same",
    )
    parser.add_argument(
        "--format",
        dest="formats",
        action="append",
        choices=("graspnet", "poses"),
        default=[],
        help="also write graspnetAPI arrays (NAME.npy) and/or PoseStamped-shaped poses "
        "(poses.json); streams the frames (repeatable)",
    )
    parser.add_argument(
        "--approach",
        choices=("camera", "normal"),
        default="camera",
        help="poses' approach axis: the camera's optical axis or the table's normal",
    )
    parser.add_argument(
        "--no-pictures",
        dest="pictures",
        action="store_false",
        help="streamed sources: no NAME.png per frame (faster)",
    )
    parser.add_argument(
        "--max-megapixels",
        type=float,
        default=None,
        help="the largest frame and resampled frame taken (default 64; about 20 bytes a pixel)",
    )
    parser.add_argument("--force", action="store_true", help="replace existing outputs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--show-card",
        metavar="MODEL",
        help="print the network card of MODEL (JSON) and exit; alone, without inputs",
    )
    return parser


def _size(text: str) -> tuple[int, int]:
    from pegg.inference.errors import InputError

    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--realsense-size {text}: expected WIDTHxHEIGHT, e.g. 640x480") from None
    return width, height


def _stream(settings: dict, progress: bool) -> int:
    """``pegg-predict`` on a bag, a RealSense or files with extra formats (module docstring)."""
    from pegg.inference.errors import InputError
    from pegg.inference.files.frames import read_intrinsics
    from pegg.inference.files.predictions import PredictionRequest, request_predictor
    from pegg.streaming import WORKERS, predict_stream
    from pegg.threads import network_threads

    source_keys = ("bag", "colour_topic", "depth_topic", "info_topic", "sync_tolerance")
    options = {k: settings.pop(k) for k in (*source_keys, "realsense", "realsense_size")}
    formats, approach = tuple(dict.fromkeys(settings.pop("formats"))), settings.pop("approach")
    frames, pictures = settings.pop("frames"), settings.pop("pictures")
    workers = settings.pop("workers")
    if frames is not None and frames < 1:
        raise InputError(f"--frames {frames}: expected at least 1")
    if workers is not None and workers < 0:
        raise InputError(f"--workers {workers}: expected 0 or more threads")
    workers = WORKERS if workers is None else workers
    if settings["threads"] is None and workers > 0:  # one core for the frames around the network
        settings["threads"] = network_threads()
    request = PredictionRequest(**settings)
    if options["bag"] is not None and options["realsense"]:
        raise InputError("--bag and --realsense: give one source")
    if (options["bag"] is not None or options["realsense"]) and request.inputs:
        raise InputError("INPUT files and --bag/--realsense: give one source")
    intrinsics = read_intrinsics(request.intrinsics) if request.intrinsics else None
    predictor = request_predictor(request)
    if options["bag"] is not None:
        from pegg.sources.bag import BagSource

        source: Any = BagSource(
            options["bag"],
            options["colour_topic"],
            options["depth_topic"],
            options["info_topic"],
            intrinsics,
            request.depth_scale,
            options["sync_tolerance"],
            frames,
        )
    elif options["realsense"]:
        from pegg.sources.realsense import open_realsense

        width, height = _size(options["realsense_size"])
        source = open_realsense(width, height, max_frames=frames)
    else:
        from pegg.sources.folder import FolderSource

        if not request.inputs:
            raise InputError("no INPUT: give colour/depth files or folders, --bag or --realsense")
        from pegg.inference.files.predictions import found_beside

        source = FolderSource(
            request.inputs, predictor.modality, request.depth_scale, intrinsics, request.depth
        )
        for note in found_beside(source.pairs, intrinsics is None, request.workspace_mask is None):
            print(f"pegg: {note}", file=sys.stderr)
    total = source.count if frames is None or source.count is None else min(frames, source.count)
    try:
        summary = predict_stream(
            source,
            request,
            formats,
            approach,
            progress,
            total,
            predictor,
            pictures,
            workers,
        )
    finally:
        if options["realsense"]:
            source.stop()
    for note in summary.notes:
        print(f"pegg: {note}", file=sys.stderr)
    if getattr(source, "skipped", 0):
        print(
            f"pegg: note: {source.skipped} colour image(s) had no depth within "
            f"--sync-tolerance {options['sync_tolerance']:g} s and were skipped",
            file=sys.stderr,
        )
    rate = summary.frames / summary.seconds if summary.seconds > 0 else float("nan")
    names = ["NAME.json", *(["NAME.png"] if pictures else [])]
    written = ", ".join([*names, *(["NAME.npy"] if "graspnet" in formats else [])])
    extra = ", poses.json" if "poses" in formats else ""
    print(
        f"{summary.frames} frame(s), {summary.grasps} grasp(s) in {summary.seconds:.1f} s "
        f"({rate:.1f} frames/s) -> {summary.out} ({written}, grasps.csv{extra})"
    )
    return 0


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
    from pegg.inference.errors import InputError
    from pegg.inference.files.limits import set_max_megapixels
    from pegg.inference.files.predictions import PredictionRequest, predict_files

    quiet = settings.pop("quiet")
    settings.pop("show_card")
    megapixels = settings.pop("max_megapixels")
    if megapixels is not None:
        set_max_megapixels(megapixels)
    streamed = settings["bag"] is not None or settings["realsense"] or settings["formats"]
    if streamed:
        return _stream(settings, progress=not quiet)
    for key in ("bag", "colour_topic", "depth_topic", "info_topic", "sync_tolerance"):
        settings.pop(key)
    for key in ("realsense", "realsense_size", "formats", "approach", "frames"):
        settings.pop(key)
    if settings.pop("workers") is not None:
        raise InputError("--workers: applies to streamed sources (--bag, --realsense, --format)")
    if not settings.pop("pictures"):
        raise InputError(
            "--no-pictures: applies to streamed sources (--bag, --realsense, --format)"
        )
    if not settings["inputs"]:
        raise InputError("no INPUT: give colour/depth files or folders, --bag or --realsense")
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
