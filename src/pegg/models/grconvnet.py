"""GR-ConvNet (Kumra et al. 2020): conv encoder, five residual blocks, transposed-conv decoder.

Layer shapes of the original (``docs/protocol.md`` section 10): 1,900,900 parameters with 4
input channels and `channel_size` 32.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import torch
from torch import nn

from .blocks import GraspHeads, GraspMaps, check_input, fit_to_size, init_conv_weights
from .original import ORIGINAL_HEADS, Original
from .registry import register_model

__all__ = ["GRConvNet", "GRResidualBlock"]


def _conv_bn_relu(conv: nn.Module, channels: int) -> nn.Sequential:
    return nn.Sequential(conv, nn.BatchNorm2d(channels), nn.ReLU())


class GRResidualBlock(nn.Module):
    """`x + BN(conv3x3(ReLU(BN(conv3x3(x)))))`, convs with bias (GR-ConvNet's block)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.conv1 = _conv_bn_relu(nn.Conv2d(channels, channels, 3, padding=1), channels)
        self.conv2 = nn.Sequential(
            nn.Conv2d(channels, channels, 3, padding=1), nn.BatchNorm2d(channels)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.conv2(self.conv1(x))


@register_model("grconvnet")
class GRConvNet(nn.Module):
    """GR-ConvNet; input `(B, in_channels, H, W)` of any side, output `GraspMaps` at `(H, W)`.

    The original returns `4 * floor(side / 4)`: the output is padded at its bottom/right by
    replicating the last row/column to `(H, W)` for sides that are not multiples of 4.
    `channel_size` is the width of the first conv (32 in the paper); `dropout` is the
    probability of an independent dropout before each linear 2x2 head (0 = off).
    """

    input_multiple = 1

    def __init__(self, in_channels: int = 4, channel_size: int = 32, dropout: float = 0.0) -> None:
        super().__init__()
        self.in_channels = in_channels
        c = channel_size
        self.encoder = nn.Sequential(
            _conv_bn_relu(nn.Conv2d(in_channels, c, 9, padding=4), c),
            _conv_bn_relu(nn.Conv2d(c, 2 * c, 4, stride=2, padding=1), 2 * c),
            _conv_bn_relu(nn.Conv2d(2 * c, 4 * c, 4, stride=2, padding=1), 4 * c),
        )
        self.residuals = nn.Sequential(*(GRResidualBlock(4 * c) for _ in range(5)))
        self.decoder = nn.Sequential(
            _conv_bn_relu(
                nn.ConvTranspose2d(4 * c, 2 * c, 4, stride=2, padding=1, output_padding=1), 2 * c
            ),
            _conv_bn_relu(
                nn.ConvTranspose2d(2 * c, c, 4, stride=2, padding=2, output_padding=1), c
            ),
            nn.ConvTranspose2d(c, c, 9, padding=4),
        )
        self.heads = GraspHeads(c, kernel_size=2, dropout=dropout)
        init_conv_weights(self)

    def forward(self, x: torch.Tensor) -> GraspMaps:
        check_input(x, "GRConvNet", self.in_channels)
        maps = self.heads(self.decoder(self.residuals(self.encoder(x))))
        return GraspMaps(*(fit_to_size(m, (x.shape[2], x.shape[3])) for m in maps))


def _released_options(
    tensors: Mapping[str, torch.Tensor], attributes: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    """``channel_size`` from the first conv; ``dropout`` from a pickled network's attributes
    (0 for a state dict or a network trained without it)."""
    root, pos = attributes.get(""), attributes.get("dropout_pos", {})
    return {
        "channel_size": int(tensors["conv1.weight"].shape[0]),
        "dropout": float(pos.get("p", 0.0)) if root and root.get("dropout") else 0.0,
    }


#: The released GR-ConvNet (``inference.models.grconvnet3.GenerativeResnet``).
ORIGINAL = Original(
    "GR-ConvNet",
    ("inference.models.grconvnet3.GenerativeResnet",),
    ("conv1.weight", "res1.conv1.weight", "conv6.weight"),
    "conv1.weight",
    224,
    [
        *(
            pair
            for i in (1, 2, 3)
            for pair in ((f"conv{i}", f"encoder.{i - 1}.0"), (f"bn{i}", f"encoder.{i - 1}.1"))
        ),
        *(
            pair
            for r in range(1, 6)
            for pair in (
                (f"res{r}.conv1", f"residuals.{r - 1}.conv1.0"),
                (f"res{r}.bn1", f"residuals.{r - 1}.conv1.1"),
                (f"res{r}.conv2", f"residuals.{r - 1}.conv2.0"),
                (f"res{r}.bn2", f"residuals.{r - 1}.conv2.1"),
            )
        ),
        ("conv4", "decoder.0.0"),
        ("bn4", "decoder.0.1"),
        ("conv5", "decoder.1.0"),
        ("bn5", "decoder.1.1"),
        ("conv6", "decoder.2"),
        *ORIGINAL_HEADS,
    ],
    re.compile(
        r"^(?P<dataset>cornell|jacquard)(?:-(?P<split>[a-z]+))?-(?P<modality>d|rgb|rgbd)"
        r"-grconvnet3-drop[01]-ch\d+$"
    ),
    _released_options,
)
