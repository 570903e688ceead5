"""``pegg-train`` / ``python train.py``: train a grasp network from the Hydra configs in ``conf/``.

Examples::

    python train.py                                   # PEGG-Net on the synthetic default
    python train.py model=pegg data=jacquard data.root=/data/jacquard
    python train.py -m sweep=ablation budget=cpu data.input_size=96  # the ablation table
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.cli.config_help import show_config_help

if TYPE_CHECKING:
    from omegaconf import DictConfig


def run(cfg: DictConfig) -> float:
    """Fit, test, and return the objective (``val/acc`` by default) for sweepers."""
    from pegg.training.run import train

    return train(cfg)


def main() -> None:
    """The console entry point (``--debug`` keeps tracebacks; see README "Troubleshooting");
    ``--help`` alone is answered without Hydra (:mod:`pegg.cli.config_help`)."""
    if show_config_help("python train.py", "train", __doc__):
        return
    import hydra

    from pegg.cli.common import CONFIG_DIR, check_command_line, report_user_errors, take_debug_flag
    from pegg.training.config_checks import check_train_values

    take_debug_flag()
    check_command_line("train", check_train_values)
    task = report_user_errors(run)
    hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="train")(task)()


if __name__ == "__main__":
    main()
