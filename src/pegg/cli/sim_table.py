"""``python -m pegg.sim.table``: the paper's closed-loop table in simulation (the library:
:mod:`pegg.sim.table`).

    python -m pegg.sim.table --trials 30 --clutter-trials 10 --networks oracle,sim_pegg_rgbd
    python -m pegg.sim.table --trials 10 --clutter-trials 3 --networks sim_ggcnn2_rgbd --noise on
    python -m pegg.sim.table --report-only --out logs/sim/table

Each cell's trials are kept as ``<out>/cells/<network>__<noise>__<scenario>.csv``; the table is
rebuilt from every cell file present, so runs with different trial counts (stated in each cell)
add up in one ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import torch

from pegg.cli.arguments import (
    CommandParser,
    check_at_least,
    check_output_folder,
    make_output_folder,
)
from pegg.devices import device_problem
from pegg.errors import ConfigError, one_line_errors
from pegg.models.shipped import available_pretrained
from pegg.sim.config import MIN_CAMERA_SIZE
from pegg.sim.table import NOISE, ORACLE, cell_text, read_cells, run_cell, write_report
from pegg.sim.trials import SCENARIOS, TrialResult


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    shipped = available_pretrained()
    parser = CommandParser(
        prog="python -m pegg.sim.table",
        description="The paper's closed-loop table (static, dynamic, clutter) in simulation.",
    )
    parser.add_argument("--trials", type=int, default=30, help="static / dynamic trials per cell")
    parser.add_argument(
        "--clutter-trials", type=int, default=10, help="clutter scenes per cell (default 10)"
    )
    parser.add_argument("--seed", type=int, default=0, help="trial seed (default 0)")
    parser.add_argument(
        "--networks",
        default=",".join([ORACLE, *shipped]),
        help=f"comma-separated: {ORACLE} and shipped networks ({', '.join(shipped) or 'none'})",
    )
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--noise", choices=("on", "off", "both"), default="both")
    parser.add_argument("--objects", type=int, default=5, help="objects per clutter scene")
    parser.add_argument("--size", type=int, default=160, help="camera image side (pixels)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--out", type=Path, default=Path("logs/sim/table"))
    parser.add_argument(
        "--report-only", action="store_true", help="rebuild results.md / .png from --out"
    )
    args = parser.parse_args(argv)
    args.networks = [n for n in args.networks.split(",") if n]
    unknown = [n for n in args.networks if n != ORACLE and n not in shipped]
    if unknown or not args.networks:
        given = f"{', '.join(unknown)} not shipped" if unknown else "no network given"
        raise ConfigError(
            f"--networks: {given}; expected {ORACLE} or one of: {', '.join(shipped) or 'none'}"
        )
    args.scenarios = [s for s in args.scenarios.split(",") if s]
    bad = [s for s in args.scenarios if s not in SCENARIOS]
    if bad or not args.scenarios:
        raise ConfigError(f"--scenarios {','.join(bad)!r}: expected some of {', '.join(SCENARIOS)}")
    for flag, value, least, what in (
        ("--trials", args.trials, 1, "static / dynamic trials per cell"),
        ("--clutter-trials", args.clutter_trials, 1, "clutter scenes per cell"),
        ("--seed", args.seed, 0, "the trials' random seed"),
        ("--objects", args.objects, 1, "objects per clutter scene"),
        ("--size", args.size, MIN_CAMERA_SIZE, "the camera image's side in pixels"),
        ("--threads", args.threads, 1, "torch CPU threads"),
    ):
        check_at_least(flag, value, least, what)
    if problem := device_problem(args.device):
        raise ConfigError(problem)
    check_output_folder("--out", args.out)
    if args.report_only and not read_cells(args.out):
        raise ConfigError(
            f"--report-only --out {args.out}: no cell files under {args.out / 'cells'}, "
            "expected the cells of earlier trials (run without --report-only first)"
        )
    return args


def trial_printer(network: str, noise: str, scenario: str) -> Callable[[TrialResult], None]:
    """Prints one line per trial of a cell."""

    def report(result: TrialResult) -> None:
        print(
            f"  {network} noise {noise} {scenario} trial {result.trial}: {result.cleared}/"
            f"{result.attempts} ({result.outcomes}), {result.wall_s:.1f} s",
            flush=True,
        )

    return report


def run_cells(args: argparse.Namespace) -> None:
    """Every cell of ``--networks`` x ``--noise`` x ``--scenarios``, each trial and cell printed."""
    noises = list(NOISE) if args.noise == "both" else [args.noise]
    for network in args.networks:
        for noise in noises:
            for scenario in args.scenarios:
                cell = run_cell(
                    network,
                    noise,
                    scenario,
                    args.clutter_trials if scenario == "clutter" else args.trials,
                    args.seed,
                    args.out,
                    size=args.size,
                    objects=args.objects,
                    device=args.device,
                    on_trial=trial_printer(network, noise, scenario),
                )
                print(f"{network} noise {noise} {scenario}: {cell_text(cell)}", flush=True)


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.report_only:
        make_output_folder("--out", args.out)
        torch.set_num_threads(max(1, args.threads))
        run_cells(args)
    settings = (
        f"Seed {args.seed}; camera {args.size} px; clutter scenes of {args.objects} objects; "
        "networks from `pegg.models.pretrained(name)` (their sidecars give how each was trained)."
    )
    md, png = write_report(args.out, settings)
    print(md.read_text())
    print(f"-> {md}, {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
