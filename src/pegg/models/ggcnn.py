"""GG-CNN (Morrison et al. 2018): a small fully convolutional encoder-decoder, all convs with bias.

Layer shapes of the original (``docs/protocol.md`` section 10): 70,196 parameters with 4 input
channels.
"""

from __future__ import annotations

import torch
from torch import nn

from .blocks import GraspHeads, GraspMaps, check_input, fit_to_size, init_conv_weights
from .original import ORIGINAL_HEADS, Original
from .registry import register_model

__all__ = ["GGCNN"]


@register_model("ggcnn")
class GGCNN(nn.Module):
    """GG-CNN; input `(B, in_channels, H, W)` of any side, output `GraspMaps` at `(H, W)`.

    The original returns the input's size only for some sides (300 -> 300; 224 -> 228,
    320 -> 324, a few sides come out 1-2 px short): the output is cropped at its bottom/right, or
    padded there by replicating the last row/column, to `(H, W)` (top-left aligned). ReLU after
    every (transposed) conv, linear 2x2 heads, Xavier-uniform conv weights.
    """

    input_multiple = 1

    def __init__(self, in_channels: int = 4) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.encoder = nn.Sequential(
            nn.Conv2d(in_channels, 32, 9, stride=3, padding=3),
            nn.ReLU(),
            nn.Conv2d(32, 16, 5, stride=2, padding=2),
            nn.ReLU(),
            nn.Conv2d(16, 8, 3, stride=2, padding=1),
            nn.ReLU(),
        )
        self.decoder = nn.Sequential(
            nn.ConvTranspose2d(8, 8, 3, stride=2, padding=1, output_padding=1),
            nn.ReLU(),
            nn.ConvTranspose2d(8, 16, 5, stride=2, padding=2, output_padding=1),
            nn.ReLU(),
            nn.ConvTranspose2d(16, 32, 9, stride=3, padding=3, output_padding=1),
            nn.ReLU(),
        )
        self.heads = GraspHeads(32, kernel_size=2)
        init_conv_weights(self)

    def forward(self, x: torch.Tensor) -> GraspMaps:
        check_input(x, "GGCNN", self.in_channels)
        maps = self.heads(self.decoder(self.encoder(x)))
        return GraspMaps(*(fit_to_size(m, (x.shape[2], x.shape[3])) for m in maps))


#: The released GG-CNN (``models.ggcnn.GGCNN``, ``*_statedict.pt`` files).
ORIGINAL = Original(
    "GG-CNN",
    ("models.ggcnn.GGCNN",),
    ("conv1.weight", "convt1.weight"),
    "conv1.weight",
    300,
    [
        ("conv1", "encoder.0"),
        ("conv2", "encoder.2"),
        ("conv3", "encoder.4"),
        ("convt1", "decoder.0"),
        ("convt2", "decoder.2"),
        ("convt3", "decoder.4"),
        *ORIGINAL_HEADS,
    ],
)
