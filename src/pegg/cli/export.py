"""``pegg-export``: a trained checkpoint as a BatchNorm-folded ONNX or OpenVINO model.

Example::

    pegg-export logs/demo/train/checkpoints/best.ckpt --format openvino --precision bf16 \\
        --out exports/demo_ov
    pegg-export pretrained:real_pegg_rgbd --format openvino --precision int8 \\
        --calibration-frames 128 --out exports/real_int8
    pegg-export pretrained:real_pegg_rgbd --format openvino --precision int8 \\
        --int8-float-layers stem,heads --out exports/real_int8_fast

Writes ``model.onnx`` (or ``model.xml`` + ``model.bin``) and ``model.json`` (the metadata, also
embedded in the model file) into ``--out``; run it with ``GraspPredictor("exports/demo_ov")``.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from pegg.cli.arguments import CommandParser
from pegg.errors import one_line_errors
from pegg.inference.errors import InputError
from pegg.inference.options import CALIBRATION_FRAMES, EXPORT_FORMATS, FLOAT_LAYERS, PRECISIONS


def build_parser() -> CommandParser:
    parser = CommandParser(
        prog="pegg-export",
        description="Export a GraspModule checkpoint to ONNX or OpenVINO IR (BatchNorm folded).",
    )
    parser.add_argument("checkpoint", help="a GraspModule checkpoint (.ckpt)")
    parser.add_argument("--format", choices=tuple(EXPORT_FORMATS), default="onnx")
    parser.add_argument(
        "--precision",
        choices=PRECISIONS,
        default="fp32",
        help="precision the model is meant to run in (bf16: --format openvino; int8: "
        "--format openvino, quantised by NNCF from synthetic calibration frames)",
    )
    parser.add_argument(
        "--calibration-frames",
        type=int,
        default=CALIBRATION_FRAMES,
        help=f"synthetic frames that calibrate an int8 export (default {CALIBRATION_FRAMES})",
    )
    parser.add_argument(
        "--int8-float-layers",
        default=None,
        help="comma-separated modules whose convolutions an int8 export keeps in fp32 (default "
        f"{','.join(FLOAT_LAYERS)}; fewer: faster, less often fp32's best grasp; "
        "docs/benchmarks.md)",
    )
    parser.add_argument(
        "--input-size",
        type=int,
        default=None,
        help="side of the square input in pixels, a multiple of the model's (default: the "
        "checkpoint's)",
    )
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--force", action="store_true", help="replace existing files in --out")
    return parser


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    """Bad input (a checkpoint that does not load, a size the model cannot take, files in the
    way, a backend not installed) ends with one line, ``pegg: <kind>: ...``, and status 2."""
    args = build_parser().parse_args(argv)
    from pegg.inference.export.quantise import DEFAULT_SETTINGS
    from pegg.inference.export.writer import export_model

    quantisation = DEFAULT_SETTINGS
    if args.int8_float_layers is not None:
        if args.precision != "int8":
            raise InputError(
                f"--int8-float-layers with --precision {args.precision}: it sets an int8 "
                "export's fp32 layers (give --precision int8)"
            )
        layers = tuple(name.strip() for name in args.int8_float_layers.split(",") if name.strip())
        quantisation = replace(DEFAULT_SETTINGS, float_layers=layers)

    result = export_model(
        args.checkpoint,
        args.out,
        args.format,
        args.precision,
        input_size=args.input_size,
        force=args.force,
        calibration_frames=args.calibration_frames,
        quantisation=quantisation,
    )
    meta = result.metadata
    low = next((p for p in ("bf16", "int8") if meta.get(f"max_abs_error_{p}") is not None), None)
    checked = (
        f"{low} run's max. difference from eager fp32 {meta[f'max_abs_error_{low}']:.1e}; "
        f"fp32 graph's {meta['max_abs_error_fp32']:.1e}"
        if low is not None
        else f"max. difference from eager fp32 {meta['max_abs_error_fp32']:.1e}"
    )
    print(
        f"{meta['model']} ({meta['modality']}, {meta['input_size']} px, {meta['precision']}) -> "
        f"{result.path} ({checked})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
