"""``pegg-calibrate``: hand-eye calibration from robot poses and ChArUco board images.

Example::

    pegg-calibrate --poses robot_poses.json --images board_views/ --intrinsics camera.json \\
        --setup eye-in-hand --board 7x5 --square 0.03 --marker 0.022 --out hand_eye.json

Prints each method's residuals and the one chosen, and writes the transform file (JSON: the
``4x4``, the method, every method's residuals, the counts). The work is
:func:`pegg.handeye.calibrate_from_files`; bad input ends with one line, ``pegg: <kind>: ...``,
exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pegg.cli.arguments import CommandParser
from pegg.errors import one_line_errors
from pegg.inference.errors import InputError

SETUP_FLAGS = {"eye-in-hand": "eye_in_hand", "eye-to-hand": "eye_to_hand"}


def board_size(text: str) -> tuple[int, int]:
    """``--board COLSxROWS``: the number of chessboard squares across and down."""
    cols, _, rows = text.lower().partition("x")
    if not (cols.isdigit() and rows.isdigit()):
        raise argparse.ArgumentTypeError(f"{text!r}: expected COLSxROWS squares, e.g. 7x5")
    return int(cols), int(rows)


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(
        prog="pegg-calibrate",
        description="Hand-eye calibration (eye-in-hand or eye-to-hand) from robot poses and "
        "ChArUco board images; writes the camera's transform as JSON.",
    )
    parser.add_argument(
        "--poses",
        type=Path,
        required=True,
        help="robot poses T_base_gripper (metres): JSON/YAML list of 4x4 or position + "
        "quaternion, or CSV with m00..m33 or x,y,z,qx,qy,qz,qw; optional image per pose",
    )
    parser.add_argument(
        "--images",
        type=Path,
        required=True,
        help="folder of board images (one per pose, sorted by name, unless the poses name them)",
    )
    parser.add_argument(
        "--intrinsics", type=Path, required=True, help="the camera's intrinsics JSON (pixels)"
    )
    parser.add_argument("--setup", choices=tuple(SETUP_FLAGS), default="eye-in-hand")
    parser.add_argument(
        "--board", type=board_size, default=(7, 5), help="squares COLSxROWS (default 7x5)"
    )
    parser.add_argument(
        "--square", type=float, default=0.03, help="square side, metres (default 0.03)"
    )
    parser.add_argument(
        "--marker", type=float, default=0.022, help="marker side, metres (default 0.022)"
    )
    parser.add_argument(
        "--dictionary", default="DICT_5X5_100", help="ArUco dictionary (default DICT_5X5_100)"
    )
    parser.add_argument(
        "--min-corners", type=int, default=6, help="fewest board corners a view needs (6)"
    )
    parser.add_argument("--out", type=Path, required=True, help="the transform file (JSON)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out")
    return parser


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    """Bad input ends with one line naming the file or flag, ``pegg: <kind>: ...``, status 2."""
    args = build_parser().parse_args(argv)
    import cv2

    from pegg.handeye import IMAGE_SUFFIXES, CharucoBoard, calibrate_from_files, write_hand_eye
    from pegg.inference.files.frames import image_camera, read_intrinsics

    if args.out.exists() and not args.force:
        raise InputError(f"--out {args.out}: exists; give --force to replace it")
    if not args.out.parent.is_dir():
        raise InputError(f"--out {args.out}: the folder {args.out.parent} does not exist")
    board = CharucoBoard(args.board[0], args.board[1], args.square, args.marker, args.dictionary)
    folder = args.images if args.images.is_dir() else args.poses.parent
    first = next((p for p in sorted(folder.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES), None)
    shape = None if first is None else cv2.imread(str(first), cv2.IMREAD_GRAYSCALE)
    if first is None or shape is None:
        raise InputError(f"--images {args.images}: no readable board image")
    camera = image_camera(read_intrinsics(args.intrinsics), shape.shape, first)
    result = calibrate_from_files(
        args.poses, args.images, camera, board, SETUP_FLAGS[args.setup], args.min_corners
    )
    for line in result.views.get("skipped", []):
        print(f"pegg: note: skipped {line}", file=sys.stderr)
    for name, residuals in result.residuals.items():
        print(f"{name:<10} {residuals.line()}{'  <- chosen' if name == result.method else ''}")
    write_hand_eye(args.out, result)
    print(
        f"{result.transform} ({result.method}, {result.views['used']} of "
        f"{result.views['poses']} views) -> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
