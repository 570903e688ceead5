"""``python -m pegg.sim.table``: the paper's closed-loop table in simulation (the library:
:mod:`pegg.sim.table`).

    python -m pegg.sim.table --trials 30 --clutter-trials 10 --networks oracle,sim_pegg_rgbd
    python -m pegg.sim.table --trials 10 --clutter-trials 3 --networks sim_ggcnn2_rgbd --noise on
    python -m pegg.sim.table --report-only --out logs/sim/table

Each cell's trials are kept as ``<out>/cells/<network>__<noise>__<scenario>.csv``; the table is
rebuilt from every cell file present, so runs with different trial counts (stated in each cell)
add up in one ``--out``. A cell already there with the asked number of trials is kept, not run
again, so after Ctrl-C (one line, ``results.md`` written for the finished cells, exit status 130)
the same command goes on where it stopped. ``<out>/table.json`` records the settings the cells
were run with (seed, camera, clutter objects, pipeline); a run with others into the same
``--out`` is refused (cells without it are the crop pipeline's, from before the record).
``--noise auto`` (the default) renders each network's training sensor.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from pegg import atomic
from pegg.cli.arguments import (
    CommandParser,
    check_at_least,
    check_output_folder,
    make_output_folder,
)
from pegg.cli.sim import MAX_TRIALS, check_trial_budget
from pegg.control.options import PIPELINES
from pegg.errors import ConfigError, one_line_errors
from pegg.models.shipped import available_pretrained
from pegg.sim.config import MIN_CAMERA_SIZE
from pegg.sim.options import ORACLE, SCENARIOS

if TYPE_CHECKING:
    from pegg.sim.trials import TrialResult

#: The exit status after Ctrl-C (128 + SIGINT, the shell's).
EXIT_INTERRUPTED = 130
SETTINGS_FILE = "table.json"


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
    parser.add_argument(
        "--noise",
        choices=("auto", "on", "off", "both"),
        default="auto",
        help="depth noise: auto (default: each network's training sensor, the oracle's off), "
        "on (the stereo-like sensor), off (the renderer's depth) or both",
    )
    parser.add_argument(
        "--pipeline",
        choices=PIPELINES,
        default="metric",
        help="metric: each network at its training scale with the jaw check (default); crop: "
        "the paper's centred crop",
    )
    parser.add_argument(
        "--max-trials",
        type=int,
        default=MAX_TRIALS,
        help=f"refuse more --trials per cell than this (default {MAX_TRIALS})",
    )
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
        ("--max-trials", args.max_trials, 1, "the most trials a cell may have"),
    ):
        check_at_least(flag, value, least, what)
    check_trial_budget("--trials", args.trials, args.max_trials, "static", 1, args.size)
    check_trial_budget(
        "--clutter-trials", args.clutter_trials, args.max_trials, "clutter", args.objects, args.size
    )
    from pegg.devices import device_problem
    from pegg.sim.table import read_cells

    if problem := device_problem(args.device):
        raise ConfigError(problem)
    check_output_folder("--out", args.out)
    if args.report_only and not read_cells(args.out):
        raise ConfigError(
            f"--report-only --out {args.out}: no cell files under {args.out / 'cells'}, "
            "expected the cells of earlier trials (run without --report-only first)"
        )
    if not args.report_only:
        check_settings(args.out, settings_of(args))
    return args


def settings_of(args: argparse.Namespace) -> dict:
    """What every cell of one ``--out`` must share (the trial counts may differ)."""
    return {
        "seed": args.seed,
        "size": args.size,
        "objects": args.objects,
        "pipeline": args.pipeline,
    }


def check_settings(out: Path, settings: dict) -> None:
    """Refuse (one line) an ``out`` whose cells were run with other settings."""
    path = out / SETTINGS_FILE
    if path.is_file():
        try:
            recorded = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise ConfigError(f"{path}: not the table's settings file ({error})") from None
    elif (out / "cells").is_dir() and any((out / "cells").glob("*__*__*.csv")):
        recorded = {"pipeline": "crop"}  # cells from before the record: the crop pipeline's
    else:
        return
    differ = {k: v for k, v in settings.items() if recorded.get(k, v) != v}
    if differ:
        was = ", ".join(f"{k} {recorded.get(k)!r}" for k in differ)
        now = ", ".join(f"{k} {v!r}" for k, v in differ.items())
        raise ConfigError(
            f"--out {out}: its cells were run with {was}, not {now}; choose another --out"
        )


def trial_printer(network: str, noise: str, scenario: str) -> Callable[[TrialResult], None]:
    """Prints one line per trial of a cell."""

    def report(result: TrialResult) -> None:
        print(
            f"  {network} noise {noise} {scenario} trial {result.trial}: {result.cleared}/"
            f"{result.attempts} ({result.outcomes}), {result.wall_s:.1f} s",
            flush=True,
        )

    return report


def noises_of(choice: str, network: str) -> list[str]:
    """The noise settings ``--noise choice`` runs ``network`` with."""
    from pegg.sim.table import NOISE, trained_noise

    if choice == "auto":
        return [trained_noise(network)]
    return list(NOISE) if choice == "both" else [choice]


def run_cells(args: argparse.Namespace) -> None:
    """Every cell of ``--networks`` x ``--noise`` x ``--scenarios``, each trial and cell
    printed; a cell already complete in ``--out`` (:func:`~pegg.sim.table.finished_cell`) is
    kept."""
    from pegg.sim.table import cell_text, finished_cell, run_cell

    for network in args.networks:
        for noise in noises_of(args.noise, network):
            for scenario in args.scenarios:
                trials = args.clutter_trials if scenario == "clutter" else args.trials
                cell = finished_cell(args.out, network, noise, scenario, trials)
                if cell is not None:
                    print(f"{network} noise {noise} {scenario}: kept {cell_text(cell)}", flush=True)
                    continue
                cell = run_cell(
                    network,
                    noise,
                    scenario,
                    trials,
                    args.seed,
                    args.out,
                    size=args.size,
                    objects=args.objects,
                    device=args.device,
                    on_trial=trial_printer(network, noise, scenario),
                    pipeline=args.pipeline,
                )
                print(f"{network} noise {noise} {scenario}: {cell_text(cell)}", flush=True)


def report(args: argparse.Namespace) -> tuple[Path, Path]:
    from pegg.sim.table import write_report

    settings = (
        f"Seed {args.seed}; camera {args.size} px; clutter scenes of {args.objects} objects; "
        f"the {args.pipeline} pipeline; networks from `pegg.models.pretrained(name)` (their "
        "sidecars give how each was trained)."
    )
    return write_report(args.out, settings)


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.report_only:
        make_output_folder("--out", args.out)
        atomic.write_text(args.out / SETTINGS_FILE, json.dumps(settings_of(args), indent=1) + "\n")
        import torch

        torch.set_num_threads(max(1, args.threads))
        try:
            run_cells(args)
        except KeyboardInterrupt:
            return interrupted(args)
    md, png = report(args)
    print(md.read_text())
    print(f"-> {md}, {png}")
    return 0


def interrupted(args: argparse.Namespace) -> int:
    """After Ctrl-C: the report of the finished cells, one line, :data:`EXIT_INTERRUPTED`."""
    from pegg.sim.table import read_cells

    done = len(read_cells(args.out))
    where = "no cell finished"
    if done:
        md, _ = report(args)
        where = f"{done} finished cell(s) in {md}"
    print(
        f"pegg: interrupted: {where}; the same command goes on from there",
        file=sys.stderr,
        flush=True,
    )
    return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
