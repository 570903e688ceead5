"""``python -m pegg.sim``: closed-loop grasping trials in simulation (the trials:
:func:`pegg.sim.trials.run_trial`).

    python -m pegg.sim --scenario static --trials 10 --seed 0 --oracle --out logs/sim/static
    python -m pegg.sim --scenario clutter --trials 3 --ckpt logs/demo/train/checkpoints/best.ckpt
    python -m pegg.sim --scenario static --trials 10 --ckpt pretrained:sim_pegg_rgbd
    python -m pegg.sim --scenario static --trials 3 --ckpt exports/demo_ov --precision bf16
    python -m pegg.sim --scenario static --trials 10 --ckpt pretrained:sim_pegg_rgbd --pipeline crop

The closed loop runs the metric-scale path (``--pipeline metric``, the default: the network at its
training scale, the table plane from the camera pose, the jaw check) or the paper's centred crop
(``--pipeline crop``). Before the first trial it prints an estimate of the run's length; more than
``--max-trials`` (default 1000) trials are refused with that estimate.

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
from typing import TYPE_CHECKING

from pegg.cli.arguments import (
    CommandParser,
    check_at_least,
    check_output_folder,
    make_output_folder,
)
from pegg.control.options import PIPELINES
from pegg.errors import ConfigError, one_line_errors
from pegg.inference.options import BACKENDS, DEPTH_CHOICES, PRECISIONS
from pegg.models.shipped import PretrainedError, resolve_checkpoint
from pegg.sim.config import MIN_CAMERA_SIZE, SimConfig
from pegg.sim.options import SCENARIOS
from pegg.world.options import OBJECT_SETS

if TYPE_CHECKING:
    from pegg.sim.graspers import GrasperFactory

#: Wall-clock seconds of one attempt at the default 160 px camera on one CPU thread (the metric
#: pipeline with PEGG-Net, tiles of 128 px, on a loaded 2-core machine; the oracle and GG-CNN2
#: take a fifth of it): the basis of the run-length estimate, an upper figure on purpose.
ATTEMPT_SECONDS = 10.0
#: Trials run without ``--max-trials`` raised: about 3 hours of static trials by the estimate.
MAX_TRIALS = 1000


def estimate_seconds(scenario: str, trials: int, objects: int, size: int = 160) -> float:
    """The run-length estimate (seconds) of ``trials`` trials of ``scenario`` (clutter: about
    1.3 attempts per object of a scene of ``objects``) at a camera of ``size`` px: the network's
    tiles do not grow with the camera, its rendering grows with the pixels."""
    attempts = 1.3 * objects if scenario == "clutter" else 1.0
    per_attempt = ATTEMPT_SECONDS * (0.8 + 0.2 * (size / 160) ** 2)
    return trials * attempts * per_attempt


def duration(seconds: float) -> str:
    """``seconds`` in the largest unit that keeps it above one (s, min, h, days)."""
    for unit, length in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= length:
            return f"{seconds / length:.1f} {unit}"
    return f"{seconds:.0f} s"


def check_trial_budget(
    flag: str, trials: int, limit: int, scenario: str, objects: int, size: int
) -> None:
    """Refuse (one line) more than ``limit`` trials, with the run's estimated length."""
    if trials > limit:
        raise ConfigError(
            f"{flag} {trials}: about {duration(estimate_seconds(scenario, trials, objects, size))}"
            f" of {scenario} trials on one CPU thread, more than --max-trials {limit} allows; "
            f"pass --max-trials {trials} to run them"
        )


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = CommandParser(
        prog="python -m pegg.sim", description="Closed-loop grasping trials in simulation."
    )
    parser.add_argument("--scenario", choices=SCENARIOS, default="static")
    parser.add_argument("--trials", type=int, default=10, help="trials (scenes) to run")
    parser.add_argument(
        "--max-trials",
        type=int,
        default=MAX_TRIALS,
        help=f"refuse more --trials than this (default {MAX_TRIALS}, about 3 h of static trials)",
    )
    parser.add_argument(
        "--pipeline",
        choices=PIPELINES,
        default="metric",
        help="metric: the network at its training scale with the jaw check (default); crop: "
        "the paper's centred crop",
    )
    parser.add_argument(
        "--checks",
        action="store_true",
        help="metric pipeline with a network: also the executability checks (finger "
        "footprints, palm, antipodal contacts, clearance) on each frame's candidates",
    )
    parser.add_argument(
        "--no-rescue",
        dest="rescue",
        action="store_false",
        help="metric pipeline with a network, without --checks: a frame none of whose "
        "candidates passes the jaw check counts as a frame without a grasp, instead of being "
        "searched again with the checks",
    )
    parser.add_argument(
        "--avoid-m",
        type=float,
        default=SimConfig.avoid_m,
        metavar="M",
        help="clutter: after a missed grasp, try candidates farther than M metres from it "
        "first (default 0: retry it unchanged; 0.03 was no better, docs/closed_loop.md)",
    )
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
        "--precision",
        choices=PRECISIONS,
        default=None,
        help="fp32, bf16 or int8 (default: auto, bf16 only where the CPU has native bf16)",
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
        ("--max-trials", args.max_trials, 1, "the most trials a run may have"),
    ):
        check_at_least(flag, value, least, what)
    if not args.avoid_m >= 0:  # NaN too
        raise ConfigError(f"--avoid-m {args.avoid_m}: expected metres >= 0 (0: retry unchanged)")
    check_trial_budget(
        "--trials", args.trials, args.max_trials, args.scenario, args.objects, args.size
    )
    from pegg.devices import device_problem
    from pegg.inference.export.writer import is_exported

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
    args.source = args.ckpt  # as given: pretrained:<name> finds its card (training depth, holes)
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
    from pegg.inference import GraspPredictor
    from pegg.sim.graspers import ORACLE_SOURCE, grasper_factory

    if args.ckpt is None:
        return grasper_factory(config, pipeline=args.pipeline), ORACLE_SOURCE
    shipped = str(args.source).startswith("pretrained:")
    predictor = GraspPredictor(
        args.source if shipped else args.ckpt,
        backend=args.backend,
        precision=args.precision,
        device=args.device,
        threads=args.threads,
    )
    if args.pipeline == "metric" and predictor.scale is None:
        raise ConfigError(
            f"--ckpt {args.ckpt}: records no training scale (metres per input pixel), which "
            "--pipeline metric needs; use --pipeline crop"
        )
    grasper = grasper_factory(
        config, predictor, args.pipeline, checks=args.checks, rescue=args.rescue
    )
    return grasper, f"{predictor} from {args.ckpt}"


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import numpy as np
    import torch

    from pegg.inference.cards import read_network_card
    from pegg.sim.graspers import network_depth
    from pegg.sim.pictures import episode_strip
    from pegg.sim.trials import run_trial, success_rate, write_trials
    from pegg.viz import save_png

    # the card is read before any work: a bad file is one line, not a traceback
    if args.ckpt is not None:
        read_network_card(args.ckpt)
    torch.set_num_threads(max(1, args.threads))
    config = SimConfig(
        camera_size=args.size,
        object_set=args.object_set,
        clutter_objects=args.objects,
        stereo=network_depth(args.depth, args.source) == "stereo",
        avoid_m=args.avoid_m,
    )
    print(f"depth: {'stereo' if config.stereo else 'perfect'} (--depth {args.depth})")
    # the network loads before any trial: a bad file or backend is one line, not a traceback
    make_grasper, source = make_grasper_factory(args, config)
    out = make_output_folder("--out", args.out) if args.out else None
    out = out or fresh_run_folder(Path("logs/sim") / args.scenario)
    print(
        f"{args.scenario}: {args.trials} trial(s), seed {args.seed}, {source}, {args.size} px, "
        f"{args.pipeline} pipeline{', executability checks' if args.checks else ''}"
        f"{', no rescue' if args.ckpt is not None and not args.rescue else ''}"
    )
    estimate = estimate_seconds(args.scenario, args.trials, args.objects, args.size)
    print(f"estimate: at most about {duration(estimate)} on one CPU thread", flush=True)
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
        if trial == 0 and args.trials > 1:
            left = result.wall_s * (args.trials - 1)
            print(f"  about {duration(left)} left at this trial's pace", flush=True)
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
