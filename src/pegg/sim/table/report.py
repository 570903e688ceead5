"""The table's report: ``results.md`` laid out like the paper's closed-loop table (a row per
network and depth-noise setting, a column per scenario, the paper's real-robot row last) and
``results.png``, its bar chart."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pegg import atomic
from pegg.sim.graspers import ORACLE_SOURCE
from pegg.sim.table.cells import NOISE, ORACLE, Cell, read_cells
from pegg.sim.trials import SCENARIOS

__all__ = ["LABELS", "PAPER", "cell_text", "table_markdown", "write_chart", "write_report"]

PAPER = {
    "static": (96.4, 93.1, 87.0),
    "dynamic": (92.8, 90.0, 85.0),
    "clutter": (89.7, 86.1, 90.1),
    "overall": (90.2,),
}
"""PEGG-Net on the real robot (docs/protocol.md, section 12): success % on household,
adversarial and tool objects per scenario, and 90.2 % overall."""

LABELS = {
    ORACLE: ORACLE_SOURCE,
    "sim_pegg_rgbd": "PEGG-Net RGB-D",
    "sim_pegg_d": "PEGG-Net D",
    "sim_ggcnn2_rgbd": "GG-CNN2 RGB-D",
    "sim_grconvnet_rgbd": "GR-ConvNet RGB-D",
}


def _label(network: str) -> str:
    return LABELS.get(network, network)


def cell_text(cell: Cell | None) -> str:
    """A cell as the table shows it: success %, then lifted / attempts (and clutter scenes)."""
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
                + " | ".join(cell_text(c) for c in row)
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
    with atomic.staged_file(path) as temp:  # the suffix stays .png: matplotlib writes by it
        fig.savefig(temp, dpi=120)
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
