"""PEGG-Net (Wang et al.): residual encoder, SPP neck, pixel-shuffle decoder, four linear heads.

Layer order and widths follow the paper's figure (``docs/protocol.md`` section 10); module names
mirror it: `stem, enc1..enc3, neck, spp, dec1..dec4, heads`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import torch
from torch import nn

from .blocks import (
    SPP,
    ConvBnAct,
    Downsample,
    GraspHeads,
    GraspMaps,
    PixelShuffleUp,
    ResidualBlock,
    check_input,
    init_conv_weights,
)
from .original import ORIGINAL_HEADS, Original
from .registry import register_model

__all__ = ["EncoderStage", "PEGGNet"]


class EncoderStage(nn.Sequential):
    """Residual block at `channels`, then a downsampling ConvBnAct to `2 * channels`, half size."""

    def __init__(self, channels: int, downsampling: str, activation: str) -> None:
        super().__init__()
        self.residual = ResidualBlock(channels, activation)
        self.down = Downsample(channels, 2 * channels, downsampling, activation)


@register_model("pegg")
class PEGGNet(nn.Module):
    """PEGG-Net; input `(B, in_channels, H, W)` with `H, W` multiples of 8, output `GraspMaps`.

    Options (the paper's ablation knobs): `activation` of every ConvBnAct except dec 4, which is
    always ReLU (`mish` default, any name `make_activation` takes); `downsampling` = `strided`
    (3x3 stride-2 conv, default) or `maxpool` (stride-1 conv then 2x2 max-pool, same parameters).
    Conv weights are Xavier-uniform. 1,383,460 parameters with 1 input channel, 1,384,324 with 4.
    """

    input_multiple = 8

    def __init__(
        self, in_channels: int = 4, activation: str = "mish", downsampling: str = "strided"
    ) -> None:
        super().__init__()
        self.in_channels = in_channels
        act = activation
        self.stem = ConvBnAct(in_channels, 32, 3, activation=act)  # 32 @ 1
        self.enc1 = EncoderStage(32, downsampling, act)  # 64 @ 1/2
        self.enc2 = EncoderStage(64, downsampling, act)  # 128 @ 1/4
        self.enc3 = EncoderStage(128, downsampling, act)  # 256 @ 1/8
        self.neck = nn.Sequential(
            ConvBnAct(256, 256, 3, activation=act), ConvBnAct(256, 128, 1, activation=act)
        )  # 128 @ 1/8
        self.spp = SPP((13, 9, 5))  # 512 @ 1/8
        self.dec1 = PixelShuffleUp(512, 256, 256, act)  # 128 @ 1/4
        self.dec2 = PixelShuffleUp(128, 128, 128, act)  # 64 @ 1/2
        self.dec3 = PixelShuffleUp(64, 64, 64, act)  # 32 @ 1
        self.dec4 = ConvBnAct(32, 32, 1, activation="relu")  # concat stem -> 64 @ 1
        self.heads = GraspHeads(64, kernel_size=3, padding=1)
        init_conv_weights(self)

    def forward(self, x: torch.Tensor) -> GraspMaps:
        check_input(x, "PEGGNet", self.in_channels, self.input_multiple)
        s = self.stem(x)
        e1 = self.enc1(s)
        e2 = self.enc2(e1)
        e3 = self.enc3(e2)
        d = self.spp(self.neck(e3))
        d = self.dec1(d, e3)
        d = self.dec2(d, e2)
        d = self.dec3(d, e1)
        d = torch.cat([self.dec4(d), s], dim=1)
        return self.heads(d)


def _cbm(original: str, ours: str) -> list[tuple[str, str]]:
    """The original's ``Conv_Bn_Activation`` (``conv``: Conv2d, BatchNorm2d, act) -> ConvBnAct."""
    return [(f"{original}.conv.0", f"{ours}.conv"), (f"{original}.conv.1", f"{ours}.bn")]


def _released_options(
    tensors: Mapping[str, torch.Tensor], attributes: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    """The released class: Mish everywhere but dec 4, stride-2 downsampling."""
    return {"activation": "mish", "downsampling": "strided"}


#: The released PEGG-Net (``models.peggnet.PEGG_NET``, ``epoch_NN_iou_0.XX`` files).
ORIGINAL = Original(
    "PEGG-Net",
    ("models.peggnet.PEGG_NET",),
    ("en_conv1.conv.0.weight", "en_resblock1.module_list.0.0.conv.0.weight"),
    "en_conv1.conv.0.weight",
    480,
    [
        *_cbm("en_conv1", "stem"),
        *(
            pair
            for i in (1, 2, 3)
            for pair in (
                *_cbm(f"en_resblock{i}.module_list.0.0", f"enc{i}.residual.conv1"),
                *_cbm(f"en_resblock{i}.module_list.0.1", f"enc{i}.residual.conv2"),
                *_cbm(f"en_conv{i + 1}", f"enc{i}.down.conv"),
            )
        ),
        *_cbm("en_conv5", "neck.0"),
        *_cbm("en_conv6", "neck.1"),
        *(pair for i in (1, 2, 3) for pair in _cbm(f"de_conv{i}", f"dec{i}.conv")),
        *_cbm("de_conv4", "dec4"),
        *ORIGINAL_HEADS,
    ],
    re.compile(
        r"_peggnet_(?P<dataset>cornell|jacquard)_(?P<modality>d|rgb|rgbd)_(?P<input_size>\d+)$"
    ),
    _released_options,
)
