"""``pegg-synth``: generate a synthetic Jacquard- or Cornell-format grasp dataset.

Examples (the demo set, then the preview in the docs)::

    pegg-synth --format jacquard --out data/synthetic_jacquard --scenes 240 --size 320 \
        --seed 0 --objects 1-4
    pegg-synth --format jacquard --scenes 6 --size 320 --objects 1-4 \
        --preview docs/images/synthetic_preview.png
"""

from __future__ import annotations

import argparse
import sys

from pegg.cli.arguments import CommandParser
from pegg.data.synthetic.options import FORMATS, MAX_OBJECTS, PRESET_NAMES, check_objects
from pegg.data.synthetic.style_options import (
    add_style_arguments,
    preset_defaults,
    style_from_arguments,
)
from pegg.errors import one_line_errors
from pegg.world.options import BACKGROUNDS, OBJECT_SETS

DEFAULT_PREVIEW = "synthetic_preview.png"
PREVIEW_SCENES = 6


def parse_objects(text: str) -> tuple[int, int]:
    """``"3"`` -> ``(3, 3)``, ``"1-3"`` -> ``(1, 3)``, within ``1..MAX_OBJECTS``."""
    try:
        lo, _, hi = text.partition("-")
        return check_objects((int(lo), int(hi or lo)))
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"expected a count K or a range MIN-MAX within 1..{MAX_OBJECTS}; got {text!r}"
        ) from err


def parse_heights(text: str) -> tuple[float, float]:
    """``"0.5"`` -> ``(0.5, 0.5)``, ``"0.25-0.55"`` -> ``(0.25, 0.55)`` metres (checked by
    :class:`~pegg.data.synthetic.generator.Views`, which loads the renderer)."""
    from pegg.data.synthetic.generator import Views

    try:
        lo, _, hi = text.partition("-")
        heights = (float(lo), float(hi or lo))
        Views(heights_m=heights)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"expected a height H or a range MIN-MAX in metres within 0.1..2; got {text!r}"
        ) from err
    return heights


def build_parser() -> CommandParser:
    parser = CommandParser(
        prog="pegg-synth",
        description="Render tabletop scenes with pybullet (CPU) and label antipodal grasps, "
        "written in the Jacquard or Cornell layout.",
    )
    parser.add_argument(
        "--format", choices=FORMATS, help="dataset layout (required without --preset)"
    )
    parser.add_argument(
        "--preset",
        choices=sorted(PRESET_NAMES),
        help="named settings: cornell = one everyday object on a plain pale table in the Cornell "
        "layout, at most 5 positive and 3 negative rectangles per image, Cornell-long openings; "
        "cornell_sl = cornell through the structured-light sensor from 0.6-0.7 m; realistic = "
        "the realistic training ranges; transfer_* = held-out sets outside them (docs/"
        "synthetic.md) (flags given explicitly override the preset's)",
    )
    parser.add_argument("--out", help="output folder (omit with --preview to only preview)")
    parser.add_argument("--scenes", type=int, default=240, help="number of scenes (default 240)")
    parser.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    parser.add_argument(
        "--size",
        type=int,
        default=1024,
        help="Jacquard image side in pixels (default 1024); Cornell is always 640x480",
    )
    parser.add_argument(
        "--objects",
        type=parse_objects,
        default=(1, 3),
        metavar="K|MIN-MAX",
        help=f"objects per scene, 1..{MAX_OBJECTS} (default 1-3)",
    )
    parser.add_argument("--background", choices=BACKGROUNDS, default="cluttered")
    parser.add_argument("--object-set", choices=OBJECT_SETS, default="mixed")
    parser.add_argument(
        "--camera-heights",
        type=parse_heights,
        metavar="H|MIN-MAX",
        help="camera height above the table per scene, metres, uniform in the range "
        "(default: the format's 0.5 m)",
    )
    parser.add_argument(
        "--tilt",
        type=float,
        default=0.0,
        metavar="DEG",
        help="tilt the camera's axis by up to DEG degrees from the vertical (default 0: top-down)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="processes rendering scenes (default 1); the files do not depend on it",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a dataset this generator wrote in --out (deletes only its own files)",
    )
    parser.add_argument(
        "--preview",
        nargs="?",
        const=DEFAULT_PREVIEW,
        metavar="PATH",
        help=f"write a PNG grid of the first scenes with their grasps (default {DEFAULT_PREVIEW})",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_style_arguments(parser)
    return parser


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from pegg.data.synthetic.generator import PRESETS, Views, generate_dataset
    from pegg.data.synthetic.preview import write_preview

    labelling: dict = {}
    if args.preset is not None:
        preset = dict(PRESETS[args.preset])
        labelling = {k: preset.pop(k) for k in ("sampling", "gripper") if k in preset}
        preset["format"] = preset.pop("fmt")
        parser.set_defaults(**preset_defaults(preset))
        args = parser.parse_args(argv)
    if args.format is None:
        parser.error("--format is required (or give a --preset)")
    if args.out is None and args.preview is None:
        parser.error("--out is required (or pass --preview alone to only write a preview)")
    common = dict(
        fmt=args.format,
        seed=args.seed,
        size=args.size,
        objects=args.objects,
        background=args.background,
        object_set=args.object_set,
        **labelling,
    )
    try:
        views = None
        if args.camera_heights is not None or args.tilt != 0.0:
            views = Views(heights_m=args.camera_heights, max_tilt_deg=args.tilt)
        if views is not None:
            common["views"] = views
        if (style := style_from_arguments(args)) is not None:
            common["style"] = style
        if args.out is not None:
            report = generate_dataset(
                out=args.out,
                scenes=args.scenes,
                overwrite=args.overwrite,
                progress=not args.quiet,
                workers=args.workers,
                **common,
            )
            print(report.summary())
        if args.preview is not None:
            path = write_preview(args.preview, scenes=min(args.scenes, PREVIEW_SCENES), **common)
            print(f"preview -> {path}")
    except (ValueError, FileExistsError, NotADirectoryError) as err:
        parser.error(str(err))
    return 0


if __name__ == "__main__":
    sys.exit(main())
