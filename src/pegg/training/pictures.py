"""Pictures of predictions for dashboards and evaluation, built on ``pegg.viz``."""

from __future__ import annotations

import numpy as np
import torch

from pegg.geometry import Grasps
from pegg.viz import grasp_figure


def input_image(x: torch.Tensor, modality: str) -> np.ndarray:
    """A displayable image of one network input ``(C, H, W)``.

    RGB inputs (``rgb``, or channels 1-3 of ``rgbd``) come back as uint8 ``(H, W, 3)``, stretched
    to the full range since the per-image mean was subtracted; depth (``d``) as float ``(H, W)``.
    """
    x = x.detach().float().cpu()
    if modality == "d":
        return x[0].numpy()
    rgb = (x[1:4] if modality == "rgbd" else x[0:3]).permute(1, 2, 0).numpy()
    low, high = float(rgb.min()), float(rgb.max())
    scaled = (rgb - low) / (high - low) if high > low else np.zeros_like(rgb)
    return (scaled * 255).round().astype(np.uint8)


def prediction_figure(
    x: torch.Tensor,
    modality: str,
    quality: torch.Tensor,
    angle: torch.Tensor,
    opening_px: torch.Tensor,
    grasps: Grasps | None,
    gt_rects: torch.Tensor | None,
    title: str | None = None,
) -> np.ndarray:
    """RGB array: the input with predicted (and ground-truth) grasps beside the three maps."""

    def arr(t):
        return None if t is None else t.detach().float().cpu().numpy()

    if grasps is not None and isinstance(grasps.centres, torch.Tensor):
        grasps = Grasps(
            *(
                arr(v)
                for v in (
                    grasps.centres,
                    grasps.angles,
                    grasps.openings,
                    grasps.jaws,
                    grasps.quality,
                )
            )
        )
    return grasp_figure(
        input_image(x, modality),
        arr(quality),
        arr(angle),
        arr(opening_px),
        grasps=grasps,
        gt_rects=arr(gt_rects),
        title=title,
    )
