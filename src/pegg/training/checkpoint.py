"""Loading a trained :class:`~pegg.training.module.GraspModule` from its checkpoint.

A checkpoint holds the module's hyperparameters (model options, loss, modality, input size) and
its weights; the network is rebuilt from the model registry, never unpickled.
"""

from __future__ import annotations

from pathlib import Path

import torch

from pegg.training.module import GraspModule

__all__ = ["load_module"]


def load_module(path: str | Path, map_location: str | torch.device = "cpu") -> GraspModule:
    """The ``GraspModule`` saved in the Lightning checkpoint at ``path``, on ``map_location``.

    Its ``hparams`` give what the network expects: ``modality``, ``input_size`` (pixels),
    ``model`` (registry options) and ``detection`` (peak-detection settings).
    """
    return GraspModule.load_from_checkpoint(str(path), map_location=torch.device(map_location))
