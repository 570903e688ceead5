"""``pegg-transfer`` / ``python -m pegg.transfer``: the transfer benchmark (the library:
:mod:`pegg.transfer`).

    pegg-transfer                                   # every shipped network, 40 scenes per set
    pegg-transfer --scenes 10 --networks sim_pegg_rgbd --ckpt logs/train/.../best.ckpt

Generates (or reuses) the held-out sets under ``--data-dir``, scores every shipped network
(and each ``--ckpt``) through the metric-scale and the centre-crop path, and the oracle, and
writes ``results.csv``, ``summary.csv``, ``results.md``, ``results.png`` and ``run.json`` into a
fresh folder under ``--out`` (a second run never touches the first's).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

from pegg.cli.arguments import CommandParser
from pegg.cli.sim import fresh_run_folder
from pegg.errors import one_line_errors
from pegg.inference.errors import InputError
from pegg.models.shipped import available_pretrained
from pegg.transfer.options import BENCHMARK_SEED, DEFAULT_SCENES, PATHS, SETS


def _names(text: str, choices: list[str] | tuple[str, ...], flag: str) -> list[str]:
    names = [n for n in text.split(",") if n]
    unknown = [n for n in names if n not in choices]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"{flag} {text!r}: expected a comma-separated list of {', '.join(choices) or 'none'}"
        )
    return names


def build_parser() -> CommandParser:
    shipped = available_pretrained()
    parser = CommandParser(
        prog="pegg-transfer",
        description="Score every shipped network (and --ckpt) on held-out synthetic sets: "
        "top-1 plausible, top-5 plausible share and the rectangle metric, through the "
        "metric-scale and the centre-crop path, beside the antipodal labeller (oracle).",
    )
    parser.add_argument(
        "--scenes", type=int, default=DEFAULT_SCENES, help=f"scenes per set ({DEFAULT_SCENES})"
    )
    parser.add_argument(
        "--seed", type=int, default=BENCHMARK_SEED, help=f"scenes' seed ({BENCHMARK_SEED})"
    )
    parser.add_argument("--size", type=int, help="image side, px (default: the presets' 320)")
    parser.add_argument(
        "--sets",
        type=lambda t: _names(t, SETS, "--sets"),
        default=list(SETS),
        help=f"comma-separated sets (default all: {','.join(SETS)})",
    )
    parser.add_argument(
        "--networks",
        type=lambda t: _names(t, shipped, "--networks"),
        default=list(shipped),
        help=f"comma-separated shipped networks (default all: {','.join(shipped) or 'none'})",
    )
    parser.add_argument(
        "--ckpt", action="append", default=[], metavar="PATH", help="also score this checkpoint"
    )
    parser.add_argument("--no-oracle", action="store_true", help="leave out the labeller's row")
    parser.add_argument("--data-dir", type=Path, default=Path("data/transfer"))
    parser.add_argument("--out", type=Path, default=Path("logs/transfer"))
    parser.add_argument("--workers", type=int, default=2, help="processes generating scenes")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    return parser


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.scenes < 1 or args.workers < 1 or args.threads < 1:
        parser.error("--scenes, --workers and --threads must be at least 1")
    for flag, folder in (("--out", args.out), ("--data-dir", args.data_dir)):
        if folder.exists() and not folder.is_dir():  # before any scene is generated
            raise InputError(f"{flag} {folder}: is a file, expected a folder")
    import torch

    from pegg.transfer import (
        benchmark_networks,
        ensure_set,
        estimate_seconds,
        run_benchmark,
        summarise,
        write_report,
    )
    from pegg.transfer.sets import set_arguments, set_folder

    torch.set_num_threads(args.threads)
    networks = benchmark_networks(args.ckpt, args.networks)
    missing = sum(
        not set_folder(args.data_dir, set_arguments(n, args.scenes, args.seed, args.size), n)
        .joinpath("camera.json")
        .is_file()
        for n in args.sets
    )
    oracle = not args.no_oracle
    estimate = estimate_seconds(
        missing, len(args.sets), args.scenes, len(networks), oracle, args.workers
    )
    print(
        f"pegg-transfer: {len(args.sets)} sets x {args.scenes} scenes ({missing} to generate), "
        f"{len(networks)} networks x {len(PATHS)} paths{' + oracle' if oracle else ''}: "
        f"estimate ~{estimate / 60:.1f} min on 2 cores",
        flush=True,
    )
    start = time.perf_counter()
    sets = [
        ensure_set(
            n, args.data_dir, args.scenes, args.seed, args.size, args.workers, not args.quiet
        )
        for n in args.sets
    ]
    out = fresh_run_folder(args.out)
    records = run_benchmark(sets, networks, oracle, args.device, progress=not args.quiet)
    summaries = summarise(records)
    command = shlex.join(["pegg-transfer", *(sys.argv[1:] if argv is None else argv)])
    settings = (
        f"`{command}`: seed {args.seed}, {args.scenes} scenes per set; networks: "
        + ", ".join(f"{n.name} ({n.source})" for n in networks)
        + "."
    )
    files = write_report(out, records, summaries, settings)
    run = {
        "command": command,
        "seed": args.seed,
        "scenes": args.scenes,
        "sets": {s.name: {"root": str(s.root), "generated": s.generated} for s in sets},
        "networks": {n.name: n.source for n in networks},
        "oracle": oracle,
        "seconds": time.perf_counter() - start,
        "files": {k: str(v) for k, v in files.items()},
    }
    (out / "run.json").write_text(json.dumps(run, indent=2) + "\n")
    print(files["results_md"].read_text())
    print(f"{time.perf_counter() - start:.0f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
