"""Stand-ins of the lineage's original networks, to write files in the released formats.

Each reproduces its original's module tree (attribute names, nesting, layer order, so the tensor
names and the pickled classes are the released ones) and its forward pass, from the published
layer descriptions. Every class claims its original module path (``__module__``);
``register_originals(monkeypatch)`` puts those modules into ``sys.modules`` for one test, so that
``torch.save(net)`` pickles the classes under their original names.
"""

from __future__ import annotations

import sys
import types

import torch
import torch.nn.functional as F
from torch import nn

PEGG_MODULE = "models.peggnet"
GRCONVNET_MODULE = "inference.models.grconvnet3"
GGCNN_MODULE = "models.ggcnn"
GGCNN2_MODULE = "models.ggcnn2"

#: Calls of any stand-in's ``__setstate__``: unpickling with these classes would record one.
UNPICKLED: list[str] = []


class _Original(nn.Module):
    def __setstate__(self, state: dict) -> None:
        UNPICKLED.append(type(self).__name__)
        super().__setstate__(state)


# --- PEGG-Net (models/peggnet.py) ----------------------------------------------------------


class Mish(_Original):
    __module__ = PEGG_MODULE

    def forward(self, x):
        return x * torch.tanh(F.softplus(x))


class Conv_Bn_Activation(_Original):
    __module__ = PEGG_MODULE

    def __init__(self, cin, cout, kernel, stride, activation):
        super().__init__()
        act = Mish() if activation == "mish" else nn.ReLU(inplace=True)
        conv = nn.Conv2d(cin, cout, kernel, stride, (kernel - 1) // 2, bias=False)
        self.conv = nn.ModuleList([conv, nn.BatchNorm2d(cout), act])

    def forward(self, x):
        for layer in self.conv:
            x = layer(x)
        return x


class ResBlock(_Original):
    __module__ = PEGG_MODULE

    def __init__(self, ch):
        super().__init__()
        pair = nn.ModuleList(
            [Conv_Bn_Activation(ch, ch, 1, 1, "mish"), Conv_Bn_Activation(ch, ch, 3, 1, "mish")]
        )
        self.module_list = nn.ModuleList([pair])

    def forward(self, x):
        for pair in self.module_list:
            h = x
            for layer in pair:
                h = layer(h)
            x = x + h
        return x


class SPP(_Original):
    __module__ = PEGG_MODULE

    def __init__(self):
        super().__init__()
        self.maxpool1 = nn.MaxPool2d(5, 1, 2)
        self.maxpool2 = nn.MaxPool2d(9, 1, 4)
        self.maxpool3 = nn.MaxPool2d(13, 1, 6)

    def forward(self, x):
        return torch.cat([self.maxpool3(x), self.maxpool2(x), self.maxpool1(x), x], dim=1)


class PixelShuffle(_Original):
    __module__ = PEGG_MODULE

    def __init__(self, factor):
        super().__init__()
        self.upscale_factor = factor

    def forward(self, x):
        return F.pixel_shuffle(x, self.upscale_factor)


class PEGG_NET(_Original):
    __module__ = PEGG_MODULE

    def __init__(self, input_channels=1):
        super().__init__()
        cba = Conv_Bn_Activation
        self.en_conv1 = cba(input_channels, 32, 3, 1, "mish")
        self.en_resblock1 = ResBlock(32)
        self.en_conv2 = cba(32, 64, 3, 2, "mish")
        self.en_resblock2 = ResBlock(64)
        self.en_conv3 = cba(64, 128, 3, 2, "mish")
        self.en_resblock3 = ResBlock(128)
        self.en_conv4 = cba(128, 256, 3, 2, "mish")
        self.en_conv5 = cba(256, 256, 3, 1, "mish")
        self.en_conv6 = cba(256, 128, 1, 1, "mish")
        self.en_spp = SPP()
        self.de_conv1 = cba(512, 256, 1, 1, "mish")
        self.de_pixshuffle1 = PixelShuffle(2)
        self.de_conv2 = cba(128, 128, 1, 1, "mish")
        self.de_pixshuffle2 = PixelShuffle(2)
        self.de_conv3 = cba(64, 64, 1, 1, "mish")
        self.de_pixshuffle3 = PixelShuffle(2)
        self.de_conv4 = cba(32, 32, 1, 1, "relu")
        for head in ("pos", "cos", "sin", "width"):
            setattr(self, f"{head}_output", nn.Conv2d(64, 1, 3, 1, 1))

    def forward(self, x):
        x1 = self.en_conv1(x)
        x2 = self.en_conv2(self.en_resblock1(x1))
        x3 = self.en_conv3(self.en_resblock2(x2))
        x4 = self.en_conv4(self.en_resblock3(x3))
        d = self.en_spp(self.en_conv6(self.en_conv5(x4)))
        d = self.de_pixshuffle1(torch.cat([self.de_conv1(d), x4], dim=1))
        d = self.de_pixshuffle2(torch.cat([self.de_conv2(d), x3], dim=1))
        d = self.de_pixshuffle3(torch.cat([self.de_conv3(d), x2], dim=1))
        d = torch.cat([self.de_conv4(d), x1], dim=1)
        return tuple(getattr(self, f"{h}_output")(d) for h in ("pos", "cos", "sin", "width"))


# --- GR-ConvNet (inference/models/grconvnet3.py) -------------------------------------------


class ResidualBlock(_Original):
    __module__ = GRCONVNET_MODULE

    def __init__(self, cin, cout, kernel=3):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, kernel, padding=1)
        self.bn1 = nn.BatchNorm2d(cin)
        self.conv2 = nn.Conv2d(cin, cout, kernel, padding=1)
        self.bn2 = nn.BatchNorm2d(cin)

    def forward(self, x):
        return x + self.bn2(self.conv2(F.relu(self.bn1(self.conv1(x)))))


class GenerativeResnet(_Original):
    __module__ = GRCONVNET_MODULE

    def __init__(
        self, input_channels=4, output_channels=1, channel_size=32, dropout=False, prob=0.0
    ):
        super().__init__()
        c = channel_size
        self.conv1 = nn.Conv2d(input_channels, c, 9, 1, 4)
        self.bn1 = nn.BatchNorm2d(c)
        self.conv2 = nn.Conv2d(c, 2 * c, 4, 2, 1)
        self.bn2 = nn.BatchNorm2d(2 * c)
        self.conv3 = nn.Conv2d(2 * c, 4 * c, 4, 2, 1)
        self.bn3 = nn.BatchNorm2d(4 * c)
        for r in range(1, 6):
            setattr(self, f"res{r}", ResidualBlock(4 * c, 4 * c))
        self.conv4 = nn.ConvTranspose2d(4 * c, 2 * c, 4, 2, 1, output_padding=1)
        self.bn4 = nn.BatchNorm2d(2 * c)
        self.conv5 = nn.ConvTranspose2d(2 * c, c, 4, 2, 2, output_padding=1)
        self.bn5 = nn.BatchNorm2d(c)
        self.conv6 = nn.ConvTranspose2d(c, c, 9, 1, 4)
        for head in ("pos", "cos", "sin", "width"):
            setattr(self, f"{head}_output", nn.Conv2d(c, output_channels, 2))
        self.dropout = dropout
        for head in ("pos", "cos", "sin", "wid"):
            setattr(self, f"dropout_{head}", nn.Dropout(p=prob))

    def forward(self, x):
        x = F.relu(self.bn1(self.conv1(x)))
        x = F.relu(self.bn2(self.conv2(x)))
        x = F.relu(self.bn3(self.conv3(x)))
        for r in range(1, 6):
            x = getattr(self, f"res{r}")(x)
        x = F.relu(self.bn4(self.conv4(x)))
        x = F.relu(self.bn5(self.conv5(x)))
        x = self.conv6(x)
        drops = ("pos", "cos", "sin", "wid")
        heads = ("pos", "cos", "sin", "width")
        return tuple(
            getattr(self, f"{h}_output")(getattr(self, f"dropout_{d}")(x) if self.dropout else x)
            for h, d in zip(heads, drops, strict=True)
        )


# --- GG-CNN and GG-CNN2 (models/ggcnn.py, models/ggcnn2.py) --------------------------------


class GGCNN(_Original):
    __module__ = GGCNN_MODULE

    def __init__(self, input_channels=1):
        super().__init__()
        self.conv1 = nn.Conv2d(input_channels, 32, 9, stride=3, padding=3)
        self.conv2 = nn.Conv2d(32, 16, 5, stride=2, padding=2)
        self.conv3 = nn.Conv2d(16, 8, 3, stride=2, padding=1)
        self.convt1 = nn.ConvTranspose2d(8, 8, 3, stride=2, padding=1, output_padding=1)
        self.convt2 = nn.ConvTranspose2d(8, 16, 5, stride=2, padding=2, output_padding=1)
        self.convt3 = nn.ConvTranspose2d(16, 32, 9, stride=3, padding=3, output_padding=1)
        for head in ("pos", "cos", "sin", "width"):
            setattr(self, f"{head}_output", nn.Conv2d(32, 1, kernel_size=2))

    def forward(self, x):
        for name in ("conv1", "conv2", "conv3", "convt1", "convt2", "convt3"):
            x = F.relu(getattr(self, name)(x))
        return tuple(getattr(self, f"{h}_output")(x) for h in ("pos", "cos", "sin", "width"))


class GGCNN2(_Original):
    __module__ = GGCNN2_MODULE

    def __init__(self, input_channels=1):
        super().__init__()
        self.features = nn.Sequential(
            nn.Conv2d(input_channels, 16, 11, padding=5),
            nn.ReLU(inplace=True),
            nn.Conv2d(16, 16, 5, padding=2),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(2, 2),
            nn.Conv2d(16, 16, 5, padding=2),
            nn.ReLU(inplace=True),
            nn.Conv2d(16, 16, 5, padding=2),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(2, 2),
            nn.Conv2d(16, 32, 5, dilation=2, padding=4),
            nn.ReLU(inplace=True),
            nn.Conv2d(32, 32, 5, dilation=4, padding=8),
            nn.ReLU(inplace=True),
            nn.UpsamplingBilinear2d(scale_factor=2),
            nn.Conv2d(32, 16, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.UpsamplingBilinear2d(scale_factor=2),
            nn.Conv2d(16, 16, 3, padding=1),
            nn.ReLU(inplace=True),
        )
        for head in ("pos", "cos", "sin", "width"):
            setattr(self, f"{head}_output", nn.Conv2d(16, 1, kernel_size=1))

    def forward(self, x):
        x = self.features(x)
        return tuple(getattr(self, f"{h}_output")(x) for h in ("pos", "cos", "sin", "width"))


_MODULES = {
    PEGG_MODULE: (Mish, Conv_Bn_Activation, ResBlock, SPP, PixelShuffle, PEGG_NET),
    GRCONVNET_MODULE: (ResidualBlock, GenerativeResnet),
    GGCNN_MODULE: (GGCNN,),
    GGCNN2_MODULE: (GGCNN2,),
}


def register_originals(monkeypatch) -> None:
    """Put the original module paths (and their parent packages) into ``sys.modules``."""
    for path, classes in _MODULES.items():
        parts = path.split(".")
        for depth in range(1, len(parts)):
            parent = ".".join(parts[:depth])
            if parent not in sys.modules:
                monkeypatch.setitem(sys.modules, parent, types.ModuleType(parent))
        module = types.ModuleType(path)
        for cls in classes:
            setattr(module, cls.__name__, cls)
        monkeypatch.setitem(sys.modules, path, module)


def randomise(net: nn.Module, seed: int = 0) -> nn.Module:
    """Random BatchNorm weights, biases and statistics (conv weights keep their random initial
    values), so that a misplaced tensor shows in the outputs; eval mode."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for module in net.modules():
            if isinstance(module, nn.BatchNorm2d):
                shape = module.running_mean.shape
                module.weight.copy_(1.0 + 0.2 * torch.randn(shape, generator=generator))
                module.bias.copy_(0.2 * torch.randn(shape, generator=generator))
                module.running_mean.copy_(0.2 * torch.randn(shape, generator=generator))
                module.running_var.copy_(0.5 + torch.rand(shape, generator=generator))
                module.num_batches_tracked.fill_(
                    int(torch.randint(1, 999, (), generator=generator))
                )
    return net.eval()
