"""``pegg-import``: released weights (PEGG-Net, GR-ConvNet, GG-CNN, GG-CNN2) -> a pegg checkpoint.

Example::

    pegg-import 220216_1426_peggnet_cornell_rgbd_224/epoch_36_iou_0.99_statedict.pt \\
        --out checkpoints/peggnet_cornell_rgbd_224.ckpt
    python eval.py ckpt_path=checkpoints/peggnet_cornell_rgbd_224.ckpt data=cornell data.root=...

A file it cannot use, or an option that does not suit it, is one line on stderr
(``pegg: <kind>: <message>``, :mod:`pegg.errors`) and exit status 2; nothing is written then, and
an existing ``--out`` is kept unless ``--force``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from pegg.cli.arguments import CommandParser
from pegg.data.modalities import MODALITIES
from pegg.errors import EXIT_USER_ERROR, ConfigError, UserError, full_tracebacks
from pegg.models.names import RELEASED_NETWORKS

PROG = "pegg-import"


def _parser() -> CommandParser:
    parser = CommandParser(
        prog=PROG,
        description="Convert released weights of PEGG-Net, GR-ConvNet, GG-CNN or GG-CNN2 (state "
        "dicts or whole pickled networks, torch's zip or legacy format) into a pegg checkpoint. "
        "No code from the file is run.",
    )
    parser.add_argument("src", help="the released file (e.g. epoch_36_iou_0.99_statedict.pt)")
    parser.add_argument("--out", required=True, help="the checkpoint to write (e.g. net.ckpt)")
    parser.add_argument(
        "--model",
        choices=list(RELEASED_NETWORKS),
        help="the network (default: detected from the file)",
    )
    parser.add_argument(
        "--modality",
        choices=list(MODALITIES),
        help="input modality (default: from the network's input channels, 1 / 3 / 4)",
    )
    parser.add_argument(
        "--input-size",
        type=int,
        help="input side in pixels (default: from the release folder's name, else the "
        "original training script's default: PEGG-Net 480, GR-ConvNet 224, GG-CNN(2) 300)",
    )
    parser.add_argument(
        "--scale",
        type=float,
        metavar="M_PER_PX",
        help="metres per input pixel at the grasp plane the network was trained at (default: "
        "the nominal value of the dataset the release folder names, else Cornell's, 0.0011)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite an existing --out")
    parser.add_argument("--debug", action="store_true", help="keep the traceback of an error")
    return parser


def _check_output(out: Path, force: bool) -> None:
    if out.is_dir():
        raise ConfigError(f"--out {out} is a folder; give the checkpoint's file name")
    if out.exists() and not force:
        raise ConfigError(f"--out {out} exists; pass --force to overwrite it")


def main(argv: list[str] | None = None) -> int:
    """Run ``pegg-import``; returns the exit status (0, or 2 for bad input)."""
    try:
        args = _parser().parse_args(argv)
    except UserError as error:
        if full_tracebacks():
            raise
        print(error.report(), file=sys.stderr)
        return error.exit_status
    from pegg.training.import_weights import import_weights, save_imported

    try:
        _check_output(Path(args.out), args.force)
        module = import_weights(args.src, args.model, args.modality, args.input_size, args.scale)
        out = save_imported(module, args.out, overwrite=args.force)
    except UserError as error:
        if args.debug or full_tracebacks():
            raise
        print(error.report(), file=sys.stderr)
        return error.exit_status
    except OSError as error:
        print(f"pegg: error: cannot write --out {args.out}: {error}", file=sys.stderr)
        return EXIT_USER_ERROR
    hp, source, scale = module.hparams, module.imported_from, module.training_scale
    assert scale is not None, "import_weights records a scale"
    options = ", ".join(f"{k} {v}" for k, v in hp["model"].items() if k != "name")
    print(
        f"{PROG}: wrote {out}\n"
        f"  network: {source['network']} ({hp['model']['name']}: {options})\n"
        f"  modality {hp['modality']}, input {hp['input_size']} px ({source['input_size_from']})\n"
        f"  from {source['source']} ({source['format']}; sha256 {source['sha256'][:16]}...)\n"
        f"  scale {scale.describe()}\n"
        f"evaluate: python eval.py ckpt_path={out} data=<cornell|jacquard> data.root=<dataset>"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
