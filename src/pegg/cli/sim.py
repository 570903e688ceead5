"""``python -m pegg.sim``: closed-loop grasping trials in simulation (the trials:
:func:`pegg.sim.trials.run_trial`).

    python -m pegg.sim --scenario static --trials 10 --seed 0 --oracle --out logs/sim/static
    python -m pegg.sim --scenario clutter --trials 3 --ckpt logs/demo/train/checkpoints/best.ckpt
    python -m pegg.sim --scenario static --trials 10 --ckpt pretrained:sim_pegg_rgbd
    python -m pegg.sim --scenario static --trials 3 --ckpt exports/demo_ov --precision bf16

Prints each trial and the success rate (objects lifted / attempts), writes ``trials.csv`` and
``episode.png`` (camera frames of the first trial's first attempt with the tracked grasp, and a
side view after the lift) into ``--out``; without ``--out``, into a fresh folder
``logs/sim/<scenario>/<date>_<time>`` per run. An ``--out`` already holding ``trials.csv`` is
refused unless ``--overwrite``. Bad flags are refused before any work, each with one
``pegg: configuration error`` line naming the flag (exit status 2).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

from pegg.cli.arguments import (
    CommandParser,
    check_at_least,
    check_output_folder,
    make_output_folder,
)
from pegg.devices import device_problem
from pegg.errors import ConfigError, one_line_errors
from pegg.inference import BACKENDS, PRECISIONS, GraspPredictor
from pegg.inference.cards import DEPTH_CHOICES, choose_depth, read_network_card
from pegg.inference.export import is_exported
from pegg.models.shipped import PretrainedError, resolve_checkpoint
from pegg.sim.config import MIN_CAMERA_SIZE, SimConfig
from pegg.sim.graspers import ORACLE_SOURCE, GrasperFactory, grasper_factory
from pegg.sim.pictures import episode_strip
from pegg.sim.trials import SCENARIOS, run_trial, success_rate, write_trials
from pegg.viz import save_png
from pegg.world import OBJECT_SETS


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = CommandParser(
        prog="python -m pegg.sim", description="Closed-loop grasping trials in simulation."
    )
    parser.add_argument("--scenario", choices=SCENARIOS, default="static")
    parser.add_argument("--trials", type=int, default=10, help="trials (scenes) to run")
    parser.add_argument("--seed", type=int, default=0)
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--ckpt",
        help="a trained GraspModule checkpoint, pretrained:<name> (a shipped one) or an "
        "exported model (pegg-export)",
    )
    source.add_argument(
        "--oracle", action="store_true", help="the simulated labeller as the network (default)"
    )
    parser.add_argument("--size", type=int, default=160, help="camera image side (pixels)")
    parser.add_argument("--objects", type=int, default=5, help="objects in a clutter scene")
    parser.add_argument("--object-set", choices=OBJECT_SETS, default="everyday")
    parser.add_argument(
        "--depth",
        choices=DEPTH_CHOICES,
        default="auto",
        help="camera depth: perfect, stereo (stereo-like noise and holes) or auto (default: the "
        "depth the network was trained on; perfect for the oracle)",
    )
    parser.add_argument(
        "--stereo",
        dest="depth",
        action="store_const",
        const="stereo",
        help="the same as --depth stereo",
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="runtime of the network (default: torch for a checkpoint, the export's own)",
    )
    parser.add_argument(
        "--precision", choices=PRECISIONS, default=None, help="fp32 (default) or bf16"
    )
    parser.add_argument("--device", default="cpu", help="device of the network (--ckpt)")
    parser.add_argument("--threads", type=int, default=1, help="CPU threads of the network")
    parser.add_argument(
        "--out", type=Path, default=None, help="default: a new logs/sim/<scenario>/<date>_<time>"
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the trials.csv already in --out"
    )
    args = parser.parse_args(argv)
    for flag, value, least, what in (
        ("--trials", args.trials, 1, "trials to run"),
        ("--seed", args.seed, 0, "the trials' random seed"),
        ("--size", args.size, MIN_CAMERA_SIZE, "the camera image's side in pixels"),
        ("--objects", args.objects, 1, "objects in a clutter scene"),
        ("--threads", args.threads, 1, "CPU threads"),
    ):
        check_at_least(flag, value, least, what)
    problem = device_problem(args.device)
    if problem:
        raise ConfigError(problem)
    if args.out is not None:
        check_output_folder("--out", args.out)
        if (args.out / "trials.csv").exists() and not args.overwrite:
            raise ConfigError(
                f"--out {args.out} already holds trials.csv from an earlier run; choose another "
                "folder, leave --out out (a new folder per run) or pass --overwrite"
            )
    if args.ckpt is None and (args.backend or args.precision):
        raise ConfigError("--backend and --precision choose how the network of --ckpt runs")
    if args.ckpt is not None and is_exported(args.ckpt):
        args.ckpt = Path(args.ckpt)
    elif args.ckpt is not None:
        try:
            path = resolve_checkpoint(args.ckpt)
        except PretrainedError as err:
            raise ConfigError(f"--ckpt: {err}") from None
        if not path.is_file():
            raise ConfigError(f"--ckpt {args.ckpt}: no such checkpoint file")
        args.ckpt = path
    return args


def fresh_run_folder(base: Path) -> Path:
    """A new folder ``base/<date>_<time>`` (``-2``, ``-3``, ... appended when taken), created."""
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    for suffix in ["", *(f"-{n}" for n in range(2, 1000))]:
        folder = base / f"{stamp}{suffix}"
        try:
            folder.mkdir(parents=True)
        except FileExistsError:
            continue
        return folder
    raise FileExistsError(f"{base}: no free folder name for {stamp}")


def make_grasper_factory(args: argparse.Namespace, config: SimConfig) -> tuple[GrasperFactory, str]:
    """The graspers of the trials and what they run: the oracle, or the network of ``--ckpt``
    (loaded once, run by ``--backend`` in ``--precision``)."""
    if args.ckpt is None:
        return grasper_factory(config), ORACLE_SOURCE
    predictor = GraspPredictor(
        args.ckpt,
        backend=args.backend,
        precision=args.precision,
        device=args.device,
        threads=args.threads,
    )
    return grasper_factory(config, predictor), f"{predictor} from {args.ckpt}"


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    # the card is read before any work: a bad file is one line, not a traceback
    card = read_network_card(args.ckpt) if args.ckpt is not None else None
    torch.set_num_threads(max(1, args.threads))
    config = SimConfig(
        camera_size=args.size,
        object_set=args.object_set,
        clutter_objects=args.objects,
        stereo=choose_depth(args.depth, card) == "stereo",
    )
    print(f"depth: {'stereo' if config.stereo else 'perfect'} (--depth {args.depth})")
    # the network loads before any trial: a bad file or backend is one line, not a traceback
    make_grasper, source = make_grasper_factory(args, config)
    out = make_output_folder("--out", args.out) if args.out else None
    out = out or fresh_run_folder(Path("logs/sim") / args.scenario)
    print(f"{args.scenario}: {args.trials} trial(s), seed {args.seed}, {source}, {args.size} px")
    results = []
    for trial in range(args.trials):
        result, attempts = run_trial(
            args.scenario, trial, args.seed, config, make_grasper, record=trial == 0
        )
        results.append(result)
        moved = ""
        if args.scenario == "dynamic":
            moved = f", moved {100 * result.moved_m:.1f} cm / {result.turned_deg:.0f} deg"
        print(
            f"  trial {trial}: {result.objects}: {result.cleared}/{result.attempts} "
            f"({result.outcomes}){moved}, {result.cycles} cycles, {result.wall_s:.1f} s"
        )
        if trial == 0 and attempts:
            picture = save_png(episode_strip(attempts[0]), out / "episode.png")
            print(f"  picture: {picture}")
    write_trials(results, out / "trials.csv")
    cleared = sum(r.cleared for r in results)
    tried = sum(r.attempts for r in results)
    cycle_ms = float(np.nanmean([r.ms_per_cycle for r in results]))
    print(
        f"{args.scenario}: success rate {cleared}/{tried} = {100 * success_rate(results):.1f} % "
        f"(objects lifted / attempts); {cycle_ms:.0f} ms per control cycle on this CPU"
    )
    print(f"per-trial results: {out / 'trials.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
