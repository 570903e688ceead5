"""GR-ConvNet (Kumra et al. 2020): conv encoder, five residual blocks, transposed-conv decoder.

Layer shapes of the original (``docs/protocol.md`` section 10): 1,900,900 parameters with 4
input channels and `channel_size` 32.
"""

from __future__ import annotations

import torch
from torch import nn

from .blocks import GraspHeads, GraspMaps, check_input, fit_to_size, init_conv_weights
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
