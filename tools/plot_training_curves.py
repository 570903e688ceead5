"""Training curves of the sim recipes from their CSV logs, as one PNG.

    python tools/plot_training_curves.py --runs logs/sim --out docs/images/sim_training.png

Reads ``<runs>/<name>/csv/metrics.csv`` of every run folder: the training loss per logged step
(smoothed over 5 points) and the held-out accuracy at each validation, against Adam steps.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_curves(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(steps, train loss, validation steps, validation accuracy)`` of one ``metrics.csv``."""
    steps, losses, val_steps, accs = [], [], [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row.get("train/loss_step"):
                steps.append(int(row["step"]))
                losses.append(float(row["train/loss_step"]))
            if row.get("val/acc"):
                val_steps.append(int(row["step"]))
                accs.append(100 * float(row["val/acc"]))
    return np.array(steps), np.array(losses), np.array(val_steps), np.array(accs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("logs/sim"))
    parser.add_argument("--out", type=Path, default=Path("docs/images/sim_training.png"))
    args = parser.parse_args(argv)
    logs = sorted(args.runs.glob("*/csv/metrics.csv"))
    if not logs:
        parser.error(f"no */csv/metrics.csv under {args.runs}")
    fig, (ax_loss, ax_acc) = plt.subplots(1, 2, figsize=(10, 3.8))
    for path in logs:
        name = path.parent.parent.name
        steps, losses, val_steps, accs = read_curves(path)
        if len(losses) >= 5:  # a centred 5-point mean, no padding at the ends
            losses, steps = np.convolve(losses, np.ones(5) / 5, mode="valid"), steps[2:-2]
        ax_loss.plot(steps, losses, label=name)
        ax_acc.plot(val_steps, accs, "o-", label=name)
    ax_loss.set_xlabel("Adam step (batch 8)")
    ax_loss.set_ylabel("training loss (smoothed)")
    ax_loss.set_yscale("log")
    ax_acc.set_xlabel("Adam step (batch 8)")
    ax_acc.set_ylabel("held-out accuracy % (240 scenes)")
    ax_acc.set_ylim(0, 100)
    for ax in (ax_loss, ax_acc):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("sim recipes (experiment=sim/<name>), synthetic approach views, 128 px, CPU")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
