"""BatchNorm folding: a copy of a grasp network in which every convolution followed by a
BatchNorm computes both at once.

In evaluation mode a ``BatchNorm2d`` after a convolution is an affine map per output channel,
``y = (x - mean) * gamma / sqrt(var + eps) + beta``; folding scales the convolution's weights by
``s = gamma / sqrt(var + eps)`` along its output channels and gives it the bias
``(bias - mean) * s + beta``. The BatchNorm becomes ``nn.Identity``, so module names (and what
``state_dict`` keys remain) are kept.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

__all__ = ["fold_batchnorm", "fold_conv_bn"]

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
