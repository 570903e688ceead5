"""Grasp-map losses: the sum over the four maps of a mean-reduced Smooth L1 or MSE term.

Targets are `(B, 4, H, W)` from `pegg.encoding.grasp_targets`, in the order of
`pegg.encoding.MAP_NAMES`: quality, cos(2 theta), sin(2 theta), opening / 150.

Each map's term may carry a weight (`weights`, default 1 each: the paper's plain sum). The
opening map is small by construction: an opening of 20 px is 0.13 after the division by 150,
and it is non-zero on a few per cent of the pixels only, so at a coarse training scale (e.g.
128 px at 3.8 mm/px, where the gripper's 85 mm is 22 px) its term is an order of magnitude below
the quality term and the network learns openings last. A larger opening weight rebalances it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from pegg.models import GraspMaps

__all__ = ["LOSS_KINDS", "GraspLoss", "build_loss"]

LOSS_KINDS = ("smooth_l1", "mse")
MAPS = GraspMaps._fields


class GraspLoss(nn.Module):
    """`total = sum(w_k * term_k)` over k in quality, cos, sin, opening; each term is
    mean-reduced.

    `kind="smooth_l1"` (PEGG-Net's default, Huber-like with threshold `beta`) or `"mse"`
    (`beta` unused). `weights`: a weight per map name (missing maps weigh 1). Computed in
    float32 whatever the prediction's dtype (autocast-safe). The returned terms are unweighted.
    """

    def __init__(
        self, kind: str = "smooth_l1", beta: float = 1.0, weights: Mapping[str, float] | None = None
    ) -> None:
        if kind not in LOSS_KINDS:
            raise ValueError(
                f"unknown loss kind {kind!r}; expected one of: {', '.join(LOSS_KINDS)}"
            )
        if beta <= 0:
            raise ValueError(f"loss beta must be > 0, got {beta}")
        weights = dict(weights or {})
        unknown = sorted(set(weights) - set(MAPS))
        if unknown:
            raise ValueError(
                f"loss weights name unknown map(s) {', '.join(map(repr, unknown))}; expected "
                f"some of: {', '.join(MAPS)}"
            )
        bad = {k: v for k, v in weights.items() if not (isinstance(v, (int, float)) and v >= 0)}
        if bad or not all(math.isfinite(float(v)) for v in weights.values()):
            raise ValueError(f"loss weights {weights!r}: expected finite numbers >= 0")
        super().__init__()
        self.kind = kind
        self.beta = beta
        self.weights = {name: float(weights.get(name, 1.0)) for name in MAPS}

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
        total = torch.stack([self.weights[name] * term for name, term in terms.items()]).sum()
        return total, terms


def build_loss(name: str = "smooth_l1", **options: Any) -> GraspLoss:
    """`GraspLoss(kind=name, **options)`; options: `beta` (Smooth L1 threshold) and
    `weights` (a weight per map name)."""
    unknown = sorted(set(options) - {"beta", "weights"})
    if unknown:
        raise ValueError(
            f"loss {name!r} got unknown option(s) {', '.join(unknown)}; accepted: beta, weights"
        )
    return GraspLoss(kind=name, **options)
