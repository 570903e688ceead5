"""GG-CNN2 (Morrison et al. 2020): dilated-conv encoder, bilinear-upsampling decoder, biased convs.

Layer shapes of the original (``docs/protocol.md`` section 10): 72,484 parameters with 4 input
channels, 66,676 with 1.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .blocks import GraspHeads, GraspMaps, check_input, init_conv_weights
from .original import ORIGINAL_HEADS, Original
from .registry import register_model

__all__ = ["GGCNN2"]


def _conv_relu(
    in_channels: int, out_channels: int, kernel_size: int, dilation: int = 1
) -> list[nn.Module]:
    padding = dilation * (kernel_size - 1) // 2
    return [
        nn.Conv2d(in_channels, out_channels, kernel_size, padding=padding, dilation=dilation),
        nn.ReLU(),
    ]


@register_model("ggcnn2")
class GGCNN2(nn.Module):
    """GG-CNN2; input `(B, in_channels, H, W)` with sides >= 4, output `GraspMaps` at `(H, W)`.

    Each bilinear upsampling (align corners) goes to the size of the matching encoder stage
    rather than exactly x2: identical to the original's x2 when the sides are multiples of 4,
    and it returns the input's size for any other side. Linear 1x1 heads, Xavier-uniform weights.
    """

    input_multiple = 1

    def __init__(self, in_channels: int = 4) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.enc1 = nn.Sequential(*_conv_relu(in_channels, 16, 11), *_conv_relu(16, 16, 5))
        self.enc2 = nn.Sequential(nn.MaxPool2d(2), *_conv_relu(16, 16, 5), *_conv_relu(16, 16, 5))
        self.enc3 = nn.Sequential(
            nn.MaxPool2d(2), *_conv_relu(16, 32, 5, dilation=2), *_conv_relu(32, 32, 5, dilation=4)
        )
        self.dec1 = nn.Sequential(*_conv_relu(32, 16, 3))
        self.dec2 = nn.Sequential(*_conv_relu(16, 16, 3))
        self.heads = GraspHeads(16, kernel_size=1)
        init_conv_weights(self)

    def forward(self, x: torch.Tensor) -> GraspMaps:
        check_input(x, "GGCNN2", self.in_channels)
        e1 = self.enc1(x)
        e2 = self.enc2(e1)
        d = self.enc3(e2)
        d = self.dec1(F.interpolate(d, size=e2.shape[2:], mode="bilinear", align_corners=True))
        d = self.dec2(F.interpolate(d, size=e1.shape[2:], mode="bilinear", align_corners=True))
        return self.heads(d)


#: The released GG-CNN2 (``models.ggcnn2.GGCNN2``). The original's ``features`` Sequential:
#: convs at 0, 2, 5, 7, 10, 12; bilinear x2 at 14 and 17, each followed by a conv (15, 18);
#: ReLUs and max-pools between hold no tensors.
ORIGINAL = Original(
    "GG-CNN2",
    ("models.ggcnn2.GGCNN2",),
    ("features.0.weight", "features.18.weight"),
    "features.0.weight",
    300,
    [
        ("features.0", "enc1.0"),
        ("features.2", "enc1.2"),
        ("features.5", "enc2.1"),
        ("features.7", "enc2.3"),
        ("features.10", "enc3.1"),
        ("features.12", "enc3.3"),
        ("features.15", "dec1.0"),
        ("features.18", "dec2.0"),
        *ORIGINAL_HEADS,
    ],
)
