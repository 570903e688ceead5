"""Overrides for tiny real trainings through the composed configs (the training tests)."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from pegg.cli.common import CONFIG_DIR

REPO = Path(__file__).resolve().parents[1]


def tiny(root, out, *extra, data="jacquard") -> list[str]:
    """Overrides for a run of two steps at 64 px on ``data`` (a dataset folder at ``root``),
    writing into ``out`` (``None``: Hydra's run folder, for runs of ``train.py``)."""
    return [
        f"data={data}",
        f"data.root={root}",
        "data.input_size=64",
        "data.batch_size=2",
        "data.num_workers=0",
        "data.batches_per_epoch=2",
        "trainer.max_epochs=1",
        "trainer.limit_val_batches=2",
        "trainer.limit_test_batches=2",
        "trainer.num_sanity_val_steps=0",
        "trainer.log_every_n_steps=1",
        "trainer.enable_progress_bar=false",
        *([f"paths.output_dir={out}"] if out is not None else []),
        "logger=csv",
        "callbacks.grasp_images.num_images=1",
        *extra,
    ]


def ggcnn_schedule(root, out, steps_per_epoch: int, *extra) -> list[str]:
    """:func:`tiny` for GG-CNN in fp32 with ``steps_per_epoch`` steps an epoch, one validation
    batch, no pictures and no test pass: the fault tests' (resume, divergence) short runs."""
    return tiny(
        root,
        out,
        "model=ggcnn",
        "trainer.precision=32-true",
        f"data.batches_per_epoch={steps_per_epoch}",
        "trainer.limit_val_batches=1",
        "callbacks.grasp_images.num_images=0",
        "test=false",
        *extra,
    )


def compose_cfg(name: str, overrides: list[str]) -> DictConfig:
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(name, overrides=overrides)
