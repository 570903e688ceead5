"""Deploy-time rewrites of a grasp network: BatchNorm folding, head fusion, cascaded pooling.

BatchNorm folding: a copy of a grasp network in which every convolution followed by a
BatchNorm computes both at once.

In evaluation mode a ``BatchNorm2d`` after a convolution is an affine map per output channel,
``y = (x - mean) * gamma / sqrt(var + eps) + beta``; folding scales the convolution's weights by
``s = gamma / sqrt(var + eps)`` along its output channels and gives it the bias
``(bias - mean) * s + beta``. The BatchNorm becomes ``nn.Identity``, so module names (and what
``state_dict`` keys remain) are kept.

Head fusion: the four ``in -> 1`` head convolutions of :class:`~pegg.models.blocks.GraspHeads`
become one ``in -> 4`` convolution whose output channels are split into the four maps. The
values are the same; a CPU backend runs one convolution with four output channels in about the
time of one with a single channel (the vector units pad the output channels), so PEGG-Net's
heads (3x3 over 64 channels at full resolution) cost a quarter as much.

Cascaded pooling: the stride-1 "same" max-pools of an :class:`~pegg.models.blocks.SPP` run one
after the other on the previous pool's output (a ``k`` pool of an ``m`` pool is the
``k + m - 1`` pool, exactly: the maximum over a window clipped at the border), so pools 5, 9, 13
cost three 5x5 pools (YOLOv5's SPPF).
"""

from __future__ import annotations

import copy
from typing import cast

import torch
from torch import nn

from pegg.models import GraspMaps
from pegg.models.blocks import SPP, GraspHeads

__all__ = [
    "CascadedSPP",
    "FusedGraspHeads",
    "deploy_copy",
    "fold_batchnorm",
    "fold_conv_bn",
    "fuse_heads",
]

_CONVS = (nn.Conv2d, nn.ConvTranspose2d)


def fold_conv_bn(conv: nn.Conv2d | nn.ConvTranspose2d, bn: nn.BatchNorm2d) -> nn.Module:
    """A new convolution (with bias) equal to ``bn(conv(x))`` with ``bn`` in evaluation mode."""
    if bn.running_mean is None or bn.running_var is None:
        raise ValueError("fold_conv_bn: the BatchNorm has no running statistics to fold")
    folded = copy.deepcopy(conv)
    with torch.no_grad():
        weight = conv.weight.double()
        scale = bn.running_var.double().add(bn.eps).rsqrt()
        if bn.weight is not None:
            scale = scale * bn.weight.double()
        shift = -bn.running_mean.double() * scale
        if bn.bias is not None:
            shift = shift + bn.bias.double()
        if conv.bias is not None:
            shift = shift + conv.bias.double() * scale
        if isinstance(conv, nn.ConvTranspose2d):  # weight (in, out / groups, kh, kw)
            groups = conv.groups
            w = weight.reshape(groups, -1, *weight.shape[1:])
            w = w * scale.reshape(groups, 1, -1, 1, 1)
            weight = w.reshape(weight.shape)
        else:  # weight (out, in / groups, kh, kw)
            weight = weight * scale.reshape(-1, 1, 1, 1)
        folded.weight = nn.Parameter(weight.to(conv.weight.dtype))
        folded.bias = nn.Parameter(shift.to(conv.weight.dtype))
    return folded


def _fold_children(module: nn.Module) -> int:
    """Fold (conv, BatchNorm) pairs that follow each other in ``nn.Sequential`` containers of
    ``module`` (in place); returns how many were folded."""
    count = 0
    for child in module.children():
        count += _fold_children(child)
    if isinstance(module, nn.Sequential):
        names = list(module._modules)
        for first, second in zip(names, names[1:], strict=False):
            conv, bn = module._modules[first], module._modules[second]
            if isinstance(conv, _CONVS) and isinstance(bn, nn.BatchNorm2d):
                module._modules[first] = fold_conv_bn(conv, bn)
                module._modules[second] = nn.Identity()
                count += 1
    return count


def fold_batchnorm(net: nn.Module) -> nn.Module:
    """An evaluation-mode copy of ``net`` with every BatchNorm that follows a convolution in a
    ``nn.Sequential`` folded into it (the original is left untouched).

    Raises ``ValueError`` if a ``BatchNorm2d`` is left that could not be folded (one that does
    not directly follow a convolution), since the exported network would then differ in kind
    from what the caller asked for.
    """
    folded = copy.deepcopy(net).eval()
    _fold_children(folded)
    left = [
        name for name, m in folded.named_modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)
    ]
    if left:
        raise ValueError(
            f"fold_batchnorm: {len(left)} BatchNorm layer(s) do not follow a convolution and "
            f"cannot be folded: {', '.join(left[:5])}"
        )
    return folded


class FusedGraspHeads(nn.Module):
    """:class:`GraspHeads` (in evaluation mode: no dropout) as one convolution ``in -> 4``
    whose output channels are the maps in ``GraspMaps`` order."""

    def __init__(self, heads: GraspHeads) -> None:
        super().__init__()
        convs = [cast(nn.Conv2d, heads.get_submodule(field)) for field in GraspMaps._fields]
        self.conv = copy.deepcopy(convs[0])
        with torch.no_grad():
            self.conv.weight = nn.Parameter(torch.cat([c.weight for c in convs]))
            self.conv.bias = nn.Parameter(torch.cat([cast(torch.Tensor, c.bias) for c in convs]))
        self.conv.out_channels = len(convs)

    def forward(self, x: torch.Tensor) -> GraspMaps:
        return GraspMaps(*self.conv(x).split(1, dim=1))


class CascadedSPP(nn.Module):
    """:class:`SPP` with its pools run in cascade, smallest first, each on the previous one's
    output; the same output (concatenated in the SPP's own order)."""

    def __init__(self, spp: SPP) -> None:
        super().__init__()
        sizes = [int(cast(int, cast(nn.MaxPool2d, pool).kernel_size)) for pool in spp.pools]
        self.order = sorted(range(len(sizes)), key=sizes.__getitem__)
        steps, previous = [], 1
        for k in sorted(sizes):
            steps.append(k - previous + 1)
            previous = k
        self.pools = nn.ModuleList(nn.MaxPool2d(k, stride=1, padding=k // 2) for k in steps)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        pooled, y = [x] * len(self.pools), x
        for index, pool in zip(self.order, self.pools, strict=True):
            y = pool(y)
            pooled[index] = y
        return torch.cat([*pooled, x], dim=1)


def _replace(net: nn.Module, kind: type[nn.Module], rewrite: type[nn.Module]) -> nn.Module:
    for name, module in list(net.named_modules()):
        if isinstance(module, kind):
            parent, _, child = name.rpartition(".")
            net.get_submodule(parent).add_module(child, rewrite(module))
    return net


def fuse_heads(net: nn.Module) -> nn.Module:
    """``net`` (changed in place, in evaluation mode, and returned) with every
    :class:`GraspHeads` replaced by its :class:`FusedGraspHeads`."""
    return _replace(net.eval(), GraspHeads, FusedGraspHeads)


def deploy_copy(net: nn.Module) -> nn.Module:
    """The copy of ``net`` that the ONNX / OpenVINO backends and exports run: BatchNorms folded,
    heads fused, SPP pools cascaded; the same maps as ``net`` in evaluation mode."""
    return _replace(fuse_heads(fold_batchnorm(net)), SPP, CascadedSPP)
