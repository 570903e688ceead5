"""Reusable network pieces: the output type, conv blocks, SPP, pixel-shuffle decoder, grasp heads.

Tensors are `(B, C, H, W)`; "same" padding keeps `H, W` at stride 1 (odd kernels only).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

__all__ = [
    "SPP",
    "ConvBnAct",
    "Downsample",
    "GraspHeads",
    "GraspMaps",
    "PixelShuffleUp",
    "ResidualBlock",
    "check_input",
    "fit_to_size",
    "init_conv_weights",
    "make_activation",
]


class GraspMaps(NamedTuple):
    """Pixel-wise network output, each map `(B, 1, H, W)` at the input's size.

    Targets they are compared with: `quality` in [0, 1], `cos` = cos(2 theta) and `sin` =
    sin(2 theta) in [-1, 1], `opening` = opening in pixels / 150 in [0, 1] (`pegg.encoding`;
    `postprocess` turns it into `opening_px`, pixels).
    """

    quality: torch.Tensor
    cos: torch.Tensor
    sin: torch.Tensor
    opening: torch.Tensor


# Element-wise activations of `torch.nn` that build without arguments; keys are the lower-case
# class names with underscores at word breaks removed (`leaky_relu` -> `leakyrelu`).
_ACTIVATIONS: dict[str, type[nn.Module]] = {
    cls.__name__.lower(): cls
    for cls in (
        nn.ReLU,
        nn.RReLU,
        nn.Hardtanh,
        nn.ReLU6,
        nn.Sigmoid,
        nn.Hardsigmoid,
        nn.Tanh,
        nn.SiLU,
        nn.Mish,
        nn.Hardswish,
        nn.ELU,
        nn.CELU,
        nn.SELU,
        nn.GELU,
        nn.Hardshrink,
        nn.LeakyReLU,
        nn.LogSigmoid,
        nn.Softplus,
        nn.Softshrink,
        nn.PReLU,
        nn.Softsign,
        nn.Tanhshrink,
        nn.Identity,
    )
}


def make_activation(name: str) -> nn.Module:
    """A fresh activation module by name, case-insensitive: `mish`, `relu`, `silu`, `gelu`,
    `leaky_relu`, `elu`, ... (any element-wise `torch.nn` activation; `identity` for none)."""
    key = name.lower().replace("_", "")
    if key not in _ACTIVATIONS:
        raise ValueError(
            f"unknown activation {name!r}; expected one of: {', '.join(sorted(_ACTIVATIONS))}"
        )
    return _ACTIVATIONS[key]()


class ConvBnAct(nn.Sequential):
    """Conv (no bias, "same" padding `k // 2`) -> BatchNorm -> activation; `CBM` with Mish."""

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int = 3,
        stride: int = 1,
        activation: str = "mish",
    ) -> None:
        if kernel_size % 2 != 1:
            raise ValueError(
                f"ConvBnAct needs an odd kernel_size for same padding, got {kernel_size}"
            )
        super().__init__()
        self.conv = nn.Conv2d(
            in_channels, out_channels, kernel_size, stride, padding=kernel_size // 2, bias=False
        )
        self.bn = nn.BatchNorm2d(out_channels)
        self.act = make_activation(activation)


class ResidualBlock(nn.Module):
    """`x + CBA3x3(CBA1x1(x))` at constant width (Darknet-style residual)."""

    def __init__(self, channels: int, activation: str = "mish") -> None:
        super().__init__()
        self.conv1 = ConvBnAct(channels, channels, 1, activation=activation)
        self.conv2 = ConvBnAct(channels, channels, 3, activation=activation)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.conv2(self.conv1(x))


class Downsample(nn.Module):
    """Halve the resolution while mapping `in_channels -> out_channels` with a 3x3 ConvBnAct.

    `mode="strided"`: the conv has stride 2. `mode="maxpool"`: stride-1 conv, then 2x2 max-pool.
    Both modes have the same parameters and the same state-dict keys.
    """

    modes = ("strided", "maxpool")

    def __init__(
        self, in_channels: int, out_channels: int, mode: str = "strided", activation: str = "mish"
    ) -> None:
        if mode not in self.modes:
            raise ValueError(
                f"unknown downsampling {mode!r}; expected one of: {', '.join(self.modes)}"
            )
        super().__init__()
        strided = mode == "strided"
        self.conv = ConvBnAct(in_channels, out_channels, 3, 2 if strided else 1, activation)
        self.pool = nn.Identity() if strided else nn.MaxPool2d(2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pool(self.conv(x))


class SPP(nn.Module):
    """Spatial pyramid pooling: stride-1 "same" max-pools, concatenated as
    `(pool13, pool9, pool5, input)` along channels (`C -> 4C`)."""

    def __init__(self, kernel_sizes: tuple[int, ...] = (13, 9, 5)) -> None:
        super().__init__()
        self.pools = nn.ModuleList(nn.MaxPool2d(k, stride=1, padding=k // 2) for k in kernel_sizes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([pool(x) for pool in self.pools] + [x], dim=1)


class PixelShuffleUp(nn.Module):
    """Decoder step: 1x1 ConvBnAct on the decoder input, concat (decoder, skip), pixel shuffle x2.

    Output channels `(out_channels + skip_channels) / 4` at twice the resolution.
    """

    def __init__(
        self, in_channels: int, out_channels: int, skip_channels: int, activation: str = "mish"
    ) -> None:
        if (out_channels + skip_channels) % 4:
            raise ValueError(
                f"PixelShuffleUp: out_channels + skip_channels = {out_channels + skip_channels} "
                "must be divisible by 4"
            )
        super().__init__()
        self.conv = ConvBnAct(in_channels, out_channels, 1, activation=activation)
        self.shuffle = nn.PixelShuffle(2)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        return self.shuffle(torch.cat([self.conv(x), skip], dim=1))


class GraspHeads(nn.Module):
    """Four linear conv heads `in_channels -> 1` (with bias): quality, cos, sin, opening.

    `dropout > 0` applies an independent dropout mask before each head (GR-ConvNet's option).
    """

    def __init__(
        self, in_channels: int, kernel_size: int, padding: int = 0, dropout: float = 0.0
    ) -> None:
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be a probability in [0, 1), got {dropout}")
        super().__init__()
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        for field in GraspMaps._fields:
            self.add_module(field, nn.Conv2d(in_channels, 1, kernel_size, padding=padding))

    def forward(self, x: torch.Tensor) -> GraspMaps:
        return GraspMaps(*(getattr(self, f)(self.dropout(x)) for f in GraspMaps._fields))


def init_conv_weights(module: nn.Module) -> None:
    """Xavier-uniform weights for every (transposed) conv in `module` (biases: torch default)."""
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
            nn.init.xavier_uniform_(m.weight)


def check_input(x: torch.Tensor, model: str, in_channels: int, multiple: int = 1) -> None:
    """Raise ValueError unless `x` is `(B, in_channels, H, W)` , sides multiples of `multiple`."""
    if x.dim() != 4 or x.shape[1] != in_channels:
        raise ValueError(f"{model}: expected input (B, {in_channels}, H, W), got {tuple(x.shape)}")
    for side, size in zip(("height", "width"), x.shape[2:], strict=True):
        if size % multiple:
            raise ValueError(
                f"{model}: input {side} {size} is not a multiple of {multiple} "
                f"(input sides must be multiples of {multiple})"
            )


def fit_to_size(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Match `x` (B, C, h, w) to `size = (H, W)` keeping the top-left corner aligned.

    Extra trailing rows/columns are cropped; missing ones are filled by replicating the last
    row/column. A no-op when the sizes already agree.
    """
    height, width = size
    x = x[:, :, :height, :width]
    pad_rows, pad_cols = height - x.shape[2], width - x.shape[3]
    if pad_rows or pad_cols:
        x = F.pad(x, (0, pad_cols, 0, pad_rows), mode="replicate")
    return x
