"""Grasp-map losses: the sum over the four maps of a mean-reduced Smooth L1 or MSE term.

Targets are `(B, 4, H, W)` from `pegg.encoding.grasp_targets`, in the order of
`pegg.encoding.MAP_NAMES`: quality, cos(2 theta), sin(2 theta), opening / 150.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from pegg.models import GraspMaps

__all__ = ["LOSS_KINDS", "GraspLoss", "build_loss"]

LOSS_KINDS = ("smooth_l1", "mse")


class GraspLoss(nn.Module):
    """`total = sum(term_k)` over k in quality, cos, sin, opening; each term is mean-reduced.

    `kind="smooth_l1"` (PEGG-Net's default, Huber-like with threshold `beta`) or `"mse"`
    (`beta` unused). Computed in float32 whatever the prediction's dtype (autocast-safe).
    """

    def __init__(self, kind: str = "smooth_l1", beta: float = 1.0) -> None:
        if kind not in LOSS_KINDS:
            raise ValueError(
                f"unknown loss kind {kind!r}; expected one of: {', '.join(LOSS_KINDS)}"
            )
        if beta <= 0:
            raise ValueError(f"loss beta must be > 0, got {beta}")
        super().__init__()
        self.kind = kind
        self.beta = beta

    def _term(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        pred, target = pred.float(), target.float()
        if self.kind == "mse":
            return F.mse_loss(pred, target)
        return F.smooth_l1_loss(pred, target, beta=self.beta)

    def forward(
        self, pred: GraspMaps, target: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """`(total, {"quality": ..., "cos": ..., "sin": ..., "opening": ...})`, scalars."""
        if target.dim() != 4 or target.shape[1] != 4:
            raise ValueError(
                f"GraspLoss: target must be (B, 4, H, W) (quality, cos, sin, opening), "
                f"got {tuple(target.shape)}"
            )
        expected = (target.shape[0], 1, *target.shape[2:])
        for name, p in zip(GraspMaps._fields, pred, strict=True):
            if tuple(p.shape) != expected:
                raise ValueError(
                    f"GraspLoss: prediction {name!r} must be {expected} to match the target, "
                    f"got {tuple(p.shape)}"
                )
        terms = {
            name: self._term(p, target[:, i : i + 1])
            for i, (name, p) in enumerate(zip(GraspMaps._fields, pred, strict=True))
        }
        return torch.stack(list(terms.values())).sum(), terms


def build_loss(name: str = "smooth_l1", **options: Any) -> GraspLoss:
    """`GraspLoss(kind=name, **options)`; the only option is `beta` (Smooth L1 threshold)."""
    unknown = sorted(set(options) - {"beta"})
    if unknown:
        raise ValueError(
            f"loss {name!r} got unknown option(s) {', '.join(unknown)}; accepted: beta"
        )
    return GraspLoss(kind=name, **options)
