"""Lightning callbacks for side work: network summary, learning rate, grasp pictures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
from lightning.pytorch.loggers import WandbLogger
from lightning.pytorch.utilities import rank_zero_info
from torch import nn

from pegg.detection import detect_grasps
from pegg.models.summary import model_summary
from pegg.training.pictures import prediction_figure
from pegg.viz import save_png


class NetworkSummary(L.Callback):
    """Prints parameters and FLOPs of the network at its input size, and the scale it is trained
    at (metres per input pixel, :mod:`pegg.scale`), when fitting starts."""

    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        hp = pl_module.hparams
        scale = getattr(pl_module, "training_scale", None)
        net = pl_module.net
        assert isinstance(net, nn.Module), "the grasp module holds its network as net"
        text = model_summary(net, hp["model"]["in_channels"], hp["input_size"], scale)
        rank_zero_info(f"{hp['model']['name']} ({hp['modality']}, {hp['input_size']} px)\n{text}")


class LearningRateLogger(L.Callback):
    """Logs the learning rate of the first parameter group each epoch (``train/lr``)."""

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.optimizers:
            lr = trainer.optimizers[0].param_groups[0]["lr"]
            pl_module.log("train/lr", lr, on_step=False, on_epoch=True, batch_size=1)


class GraspImageLogger(L.Callback):
    """Each validation epoch, draws the first ``num_images`` validation inputs with their predicted
    and ground-truth grasps beside the quality, angle and opening maps; writes them as one PNG
    (``out_dir/val_epoch{N}.png``) and logs them to Weights & Biases when it is a logger."""

    def __init__(self, num_images: int = 4, every_n_epochs: int = 1, out_dir: str | None = None):
        self.num_images = num_images
        self.every_n_epochs = max(1, every_n_epochs)
        self.out_dir = Path(out_dir) if out_dir else None
        self._batch: dict[str, Any] | None = None

    def _active(self, trainer: L.Trainer) -> bool:
        return (
            not trainer.sanity_checking
            and trainer.is_global_zero
            and self.num_images > 0
            and trainer.current_epoch % self.every_n_epochs == 0
        )

    def on_validation_batch_end(
        self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0
    ):
        if batch_idx == 0 and self._active(trainer) and outputs is not None:
            n = self.num_images
            self._batch = {
                "x": batch["x"][:n].detach().cpu(),
                "rects": [r.detach().cpu() for r in batch["rects"][:n]],
                **{k: v[:n].detach().cpu() for k, v in outputs.items()},
            }

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if self._batch is None:
            return
        b, self._batch = self._batch, None
        hp = pl_module.hparams
        grasps = detect_grasps(b["quality"], b["angle"], b["opening_px"], **hp["detection"])
        figures = [
            prediction_figure(
                b["x"][i],
                hp["modality"],
                b["quality"][i],
                b["angle"][i],
                b["opening_px"][i],
                grasps[i],
                b["rects"][i],
                title=f"epoch {trainer.current_epoch} image {i}",
            )
            for i in range(len(grasps))
        ]
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            save_png(
                np.concatenate(figures, axis=0),
                self.out_dir / f"val_epoch{trainer.current_epoch:03d}.png",
            )
        for logger in trainer.loggers:
            if isinstance(logger, WandbLogger):
                logger.log_image(key="val/grasps", images=figures, step=trainer.global_step)
