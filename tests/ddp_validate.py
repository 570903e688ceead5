"""Validate a checkpoint with ``trainer=<name>`` and print rank 0's metrics as one JSON line.

    python tests/ddp_validate.py CKPT DATA_ROOT TRAINER OUT_DIR

A helper of ``test_ddp.py``, run as a script so that Lightning's DDP launcher can start the
second process by running it again.
"""

import json
import sys

import lightning as L
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from pegg.cli.common import CONFIG_DIR
from pegg.training.checkpoint import load_module


class ImageCounts(L.Callback):
    """The validation metric's ``correct`` and ``total`` summed over the processes, read before
    Lightning resets the metric."""

    counts: dict[str, int] = {}

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        metric = pl_module.val_metric
        self.counts = {
            name: int(trainer.strategy.reduce(getattr(metric, name).float(), reduce_op="sum"))
            for name in ("correct", "total")
        }


def main(ckpt: str, root: str, trainer_name: str, out: str) -> None:
    overrides = [
        f"trainer={trainer_name}",
        "data=jacquard",
        f"data.root={root}",
        "data.input_size=64",
        "data.batch_size=2",
        "data.num_workers=0",
        "data.train_fraction=0.5",
        f"paths.output_dir={out}",
        "trainer.enable_progress_bar=false",
        "trainer.precision=32-true",
    ]
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose("train", overrides=overrides)
    module = load_module(ckpt)
    datamodule = instantiate(cfg.data, _convert_="all")
    counts = ImageCounts()
    trainer = instantiate(cfg.trainer, logger=False, enable_checkpointing=False, callbacks=[counts])
    (metrics,) = trainer.validate(module, datamodule=datamodule, verbose=False)
    if trainer.is_global_zero:
        report = {
            "world_size": trainer.world_size,
            "val_images": len(datamodule.val_dataset),
            **counts.counts,
            **metrics,
        }
        print(json.dumps(report))


if __name__ == "__main__":
    main(*sys.argv[1:5])
