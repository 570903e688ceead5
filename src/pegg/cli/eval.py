"""``pegg-eval`` / ``python eval.py``: score a checkpoint with the rectangle metric.

Example::

    python eval.py ckpt_path=logs/train/runs/.../checkpoints/best.ckpt data=cornell data.root=...

Prints the accuracy (and, on sets with object masks and a ``camera.json``, the plausibility
score: top-1 plausible rate and plausible share of the top 5); writes ``results.csv`` (one row
per image), ``summary.json`` and ``pictures.png`` (the most confident images with their grasps
and maps) to the run folder.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.cli.config_help import show_config_help
from pegg.inference.options import BACKENDS, PRECISION_CHOICES

if TYPE_CHECKING:
    from omegaconf import DictConfig


def check_eval_command(cfg: DictConfig) -> None:
    """:func:`~pegg.training.config_checks.check_eval_values`, how the network runs
    (``backend``, ``precision``, ``threads``), ``num_pictures`` and that ``ckpt_path`` is given,
    before any data is read."""
    from omegaconf import OmegaConf

    from pegg.errors import ConfigError
    from pegg.training.config_checks import check_choice, check_eval_values, check_number

    check_eval_values(cfg)
    check_choice(cfg, "backend", BACKENDS)
    check_choice(cfg, "precision", PRECISION_CHOICES)
    check_number(
        cfg,
        "threads",
        "null or a whole number >= 1 (CPU threads of onnxruntime / openvino)",
        integer=True,
        low=1,
        optional=True,
    )
    check_number(
        cfg,
        "num_pictures",
        "a whole number >= 0 (pictures of predicted grasps)",
        integer=True,
        low=0,
    )
    if OmegaConf.is_missing(cfg, "ckpt_path"):
        raise ConfigError(
            "ckpt_path: not given; expected the network to score, e.g. "
            "ckpt_path=logs/train/runs/<run>/checkpoints/best.ckpt or ckpt_path=pretrained:<name>"
        )


def run(cfg: DictConfig) -> float:
    from pegg.evaluation import evaluate

    physics = None
    if cfg.get("physics"):
        from pegg.sim.physics import PhysicsChecker  # the cli is the top stage: it may use sim

        physics = PhysicsChecker
    summary = evaluate(cfg, physics)
    lifted = ""
    if "lift_rate" in summary:
        lifted = (
            f"\nphysics-checked: {summary['lift_rate'] * 100:.1f} % lifted "
            f"({summary['lifted']}/{summary['images']} best grasps executed in pybullet)"
        )
    if "label_lift_rate" in summary:
        lifted += (
            f"; labelled grasps: {summary['label_lift_rate'] * 100:.1f} % lifted "
            f"({summary['label_lifted']}/{summary['images']}, one per image)"
        )
    if "top1_plausible" in summary:
        lifted += (
            f"\nplausible (object masks): best grasp {summary['top1_plausible'] * 100:.1f} %, "
            f"{summary['top5_plausible_share'] * 100:.1f} % of the top-5 slots"
        )
    print(
        f"accuracy {summary['accuracy'] * 100:.1f} % ({summary['correct']}/{summary['images']} "
        f"images, {summary['model']}, {summary['modality']}, {summary['input_size']} px, "
        f"{summary['split']} split){lifted}\nper-image results: {summary['results_csv']}\n"
        f"pictures: {summary['pictures']}"
    )
    if "jacquard_output" in summary:
        print(f"Jacquard submission: {summary['jacquard_output']}")
    return summary["accuracy"]


def main() -> None:
    """The console entry point (``--debug`` keeps tracebacks; see README "Troubleshooting");
    ``--help`` alone is answered without Hydra (:mod:`pegg.cli.config_help`)."""
    if show_config_help("python eval.py", "eval", __doc__):
        return
    import hydra

    from pegg.cli.common import CONFIG_DIR, check_command_line, report_user_errors, take_debug_flag

    take_debug_flag()
    check_command_line("eval", check_eval_command)
    task = report_user_errors(run)
    hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="eval")(task)()


if __name__ == "__main__":
    main()
