"""``pegg-export``: a trained checkpoint as a BatchNorm-folded ONNX or OpenVINO model.

Example::

    pegg-export logs/demo/train/checkpoints/best.ckpt --format openvino --precision bf16 \\
        --out exports/demo_ov

Writes ``model.onnx`` (or ``model.xml`` + ``model.bin``) and ``model.json`` (the metadata, also
embedded in the model file) into ``--out``; run it with ``GraspPredictor("exports/demo_ov")``.
"""

from __future__ import annotations

import sys

from pegg.cli.arguments import CommandParser
from pegg.errors import one_line_errors
from pegg.inference.export import EXPORT_FORMATS, export_model
from pegg.inference.runtimes import PRECISIONS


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
        help="precision the model is meant to run in (bf16: --format openvino)",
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
    result = export_model(
        args.checkpoint,
        args.out,
        args.format,
        args.precision,
        input_size=args.input_size,
        force=args.force,
    )
    meta = result.metadata
    bf16 = meta.get("max_abs_error_bf16")
    checked = (
        f"bf16 run's max. difference from eager fp32 {bf16:.1e}; fp32 graph's "
        f"{meta['max_abs_error_fp32']:.1e}"
        if bf16 is not None
        else f"max. difference from eager fp32 {meta['max_abs_error_fp32']:.1e}"
    )
    print(
        f"{meta['model']} ({meta['modality']}, {meta['input_size']} px, {meta['precision']}) -> "
        f"{result.path} ({checked})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
