"""``python -m pegg.sim.table``: the paper's closed-loop table in simulation.

Static, dynamic and clutter trials (:func:`pegg.sim.trials.run_trial`, fixed seeds) for each
shipped network (:mod:`pegg.models.shipped`) and the oracle, with the depth noise off (the
renderer's depth) and on (the stereo-like sensor), written as ``results.md`` / ``results.png``
laid out like the paper's table, the paper's real-robot figures beside ours.

    python -m pegg.sim.table --trials 30 --clutter-trials 10 --networks oracle,sim_pegg_rgbd
    python -m pegg.sim.table --trials 10 --clutter-trials 3 --networks sim_ggcnn2_rgbd --noise on
    python -m pegg.sim.table --report-only --out logs/sim/table

Each cell's trials are kept as ``<out>/cells/<network>__<noise>__<scenario>.csv``; the table is
rebuilt from every cell file present, so runs with different trial counts (stated in each cell)
add up in one ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pegg import atomic

__all__ = [
    "NOISE",
    "PAPER",
    "Cell",
    "main",
    "read_cell",
    "read_cells",
    "table_markdown",
    "write_chart",
    "write_report",
]

ORACLE = "oracle"
NOISE = {"off": False, "on": True}
"""``--noise`` settings: the simulator's ``SimConfig.stereo``."""
SCENARIOS = ("static", "dynamic", "clutter")

PAPER = {
    "static": (96.4, 93.1, 87.0),
    "dynamic": (92.8, 90.0, 85.0),
    "clutter": (89.7, 86.1, 90.1),
    "overall": (90.2,),
}
"""PEGG-Net on the real robot (docs/protocol.md, section 12): success % on household,
adversarial and tool objects per scenario, and 90.2 % overall."""

LABELS = {
    ORACLE: "oracle (antipodal labeller)",
    "sim_pegg_rgbd": "PEGG-Net RGB-D",
    "sim_pegg_d": "PEGG-Net D",
    "sim_ggcnn2_rgbd": "GG-CNN2 RGB-D",
    "sim_grconvnet_rgbd": "GR-ConvNet RGB-D",
}


@dataclass(frozen=True)
class Cell:
    """The trials of one network, noise setting and scenario: trials run, attempts made and
    objects lifted (static / dynamic: one attempt per trial)."""

    network: str
    noise: str
    scenario: str
    trials: int
    attempts: int
    lifted: int

    @property
    def rate(self) -> float:
        """Objects lifted / attempts (``nan`` without attempts)."""
        return self.lifted / self.attempts if self.attempts else math.nan


def cell_path(out: Path, network: str, noise: str, scenario: str) -> Path:
    return out / "cells" / f"{network}__{noise}__{scenario}.csv"


def read_cell(path: Path) -> Cell:
    """A cell file (``<network>__<noise>__<scenario>.csv``, one ``TrialResult`` row per trial)."""
    network, noise, scenario = path.stem.split("__")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    attempts = sum(int(r["attempts"]) for r in rows)
    return Cell(network, noise, scenario, len(rows), attempts, sum(int(r["cleared"]) for r in rows))


def read_cells(out: Path) -> list[Cell]:
    """Every cell file under ``out/cells`` as a :class:`Cell`."""
    return [read_cell(path) for path in sorted((out / "cells").glob("*__*__*.csv"))]


def _label(network: str) -> str:
    return LABELS.get(network, network)


def _fmt(cell: Cell | None) -> str:
    if cell is None:
        return "not run"
    if not cell.attempts:
        return f"— (0 attempts, {cell.trials} trials)"
    trials = f", {cell.trials} scenes" if cell.scenario == "clutter" else ""
    return f"{100 * cell.rate:.1f} ({cell.lifted}/{cell.attempts}{trials})"


def _overall(cells: Sequence[Cell]) -> str:
    attempts = sum(c.attempts for c in cells)
    if not attempts:
        return "—"
    return f"{100 * sum(c.lifted for c in cells) / attempts:.1f}"


def _networks(cells: Sequence[Cell]) -> list[str]:
    order = list(LABELS)
    names = {c.network for c in cells}
    return sorted(names, key=lambda n: (order.index(n) if n in order else len(order), n))


def table_markdown(cells: Sequence[Cell]) -> str:
    """The table: one row per network and noise setting, a column per scenario (success % =
    lifted / attempts, the counts in parentheses) and the overall rate, then the paper's row."""
    index = {(c.network, c.noise, c.scenario): c for c in cells}
    lines = [
        "| network | depth noise | static % | dynamic % | clutter % | overall % |",
        "|---|---|---|---|---|---|",
    ]
    for network in _networks(cells):
        for noise in NOISE:
            row = [index.get((network, noise, s)) for s in SCENARIOS]
            if not any(row):
                continue
            present = [c for c in row if c is not None]
            lines.append(
                f"| {_label(network)} | {noise} | "
                + " | ".join(_fmt(c) for c in row)
                + f" | {_overall(present)} |"
            )
    paper = [" / ".join(f"{v:.1f}" for v in PAPER[s]) for s in SCENARIOS]
    lines.append(
        "| paper: PEGG-Net RGB-D, real robot (household / adversarial / tools) | real sensor | "
        + " | ".join(paper)
        + f" | {PAPER['overall'][0]:.1f} |"
    )
    return "\n".join(lines) + "\n"


def write_chart(cells: Sequence[Cell], path: Path) -> Path:
    """Bar chart: each network's success per scenario (noise off and on), beside the paper's
    PEGG-Net (mean over its three object sets)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    index = {(c.network, c.noise, c.scenario): c for c in cells}
    bars = [
        (f"{_label(n)}\nnoise {noise}", [index.get((n, noise, s)) for s in SCENARIOS])
        for n in _networks(cells)
        for noise in NOISE
        if any(index.get((n, noise, s)) for s in SCENARIOS)
    ]
    paper = [float(np.mean(PAPER[s])) for s in SCENARIOS]
    width = 0.8 / (len(bars) + 1)
    fig, ax = plt.subplots(figsize=(11, 4))
    x = np.arange(len(SCENARIOS))
    for k, (label, row) in enumerate(bars):
        values = [100 * c.rate if c is not None and c.attempts else 0.0 for c in row]
        ax.bar(x + k * width, values, width, label=label)
    ax.bar(x + len(bars) * width, paper, width, label="paper PEGG-Net\n(real robot)", color="k")
    ax.set_xticks(x + 0.4 - width / 2, SCENARIOS)
    ax.set_ylabel("success % (lifted / attempts)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("closed-loop grasping in simulation")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_report(out: Path, settings: str = "") -> tuple[Path, Path]:
    """``results.md`` and ``results.png`` in ``out`` from its cell files."""
    cells = read_cells(out)
    if not cells:
        raise FileNotFoundError(f"{out}: no cell files under {out / 'cells'}; run the trials first")
    text = (
        "# Closed-loop grasping in simulation (`python -m pegg.sim.table`)\n\n"
        "Success % = objects lifted / attempts (static, dynamic: one attempt per trial; clutter: "
        "5 objects per scene, attempts until the table is clear); counts in parentheses. "
        "Depth noise `on` is the stereo-like sensor's depth.\n"
        + (f"\n{settings}\n" if settings else "")
        + "\n"
        + table_markdown(cells)
    )
    md = out / "results.md"
    atomic.write_text(md, text)
    return md, write_chart(cells, out / "results.png")


def _grasper_factory(network: str, config, device: str) -> Callable:
    """``make_grasper(intrinsics, rng)`` for ``run_trial``: the oracle or a shipped network."""
    from pegg.control.grasper import ClosedLoopGrasper
    from pegg.models.shipped import pretrained
    from pegg.sim.oracle import OraclePredictor

    if network == ORACLE:

        def oracle(intrinsics, rng):
            return ClosedLoopGrasper(
                OraclePredictor(intrinsics, rng),
                "d",
                config.camera_size,
                intrinsics,
                approach_m=config.approach_m,
            )

        return oracle
    path = pretrained(network)
    loaded: dict = {}

    def shipped(intrinsics, rng):
        if "grasper" not in loaded:
            loaded["grasper"] = ClosedLoopGrasper.from_checkpoint(
                path, intrinsics, device=device, approach_m=config.approach_m
            )
        return loaded["grasper"]

    return shipped


def run_cell(
    network: str, noise: str, scenario: str, trials: int, seed: int, out: Path, args
) -> Cell:
    """Run one cell's trials and write its CSV (trials ``0..trials-1`` of ``seed``)."""
    from pegg.sim.config import SimConfig
    from pegg.sim.trials import run_trial

    config = SimConfig(camera_size=args.size, clutter_objects=args.objects, stereo=NOISE[noise])
    make_grasper = _grasper_factory(network, config, args.device)
    rows = []
    for trial in range(trials):
        result, _ = run_trial(scenario, trial, seed, config, make_grasper)
        rows.append(result.row())
        print(
            f"  {network} noise {noise} {scenario} trial {trial}: {result.cleared}/"
            f"{result.attempts} ({result.outcomes}), {result.wall_s:.1f} s",
            flush=True,
        )
    path = cell_path(out, network, noise, scenario)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing(path, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return read_cell(path)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from pegg.models.shipped import available_pretrained

    shipped = available_pretrained()
    parser = argparse.ArgumentParser(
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
    if unknown:
        parser.error(
            f"--networks: {', '.join(unknown)} not shipped; expected {ORACLE} or one of: "
            f"{', '.join(shipped) or 'none'}"
        )
    args.scenarios = [s for s in args.scenarios.split(",") if s]
    bad = [s for s in args.scenarios if s not in SCENARIOS]
    if bad:
        parser.error(f"--scenarios: {', '.join(bad)}; expected some of {', '.join(SCENARIOS)}")
    if args.trials < 1 or args.clutter_trials < 1:
        parser.error("--trials and --clutter-trials must be at least 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.report_only:
        import torch

        torch.set_num_threads(max(1, args.threads))
        noises = list(NOISE) if args.noise == "both" else [args.noise]
        for network in args.networks:
            for noise in noises:
                for scenario in args.scenarios:
                    trials = args.clutter_trials if scenario == "clutter" else args.trials
                    cell = run_cell(network, noise, scenario, trials, args.seed, args.out, args)
                    print(f"{network} noise {noise} {scenario}: {_fmt(cell)}", flush=True)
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
