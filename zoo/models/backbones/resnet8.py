"""ResNet-8 as in DroNet (Loquercio et al., RA-L 2018).

conv5x5(32)/2 -> max-pool 3x3/2 -> three residual blocks (32, 64, 128 filters, stride 2; each
BN-ReLU-conv3x3/2, BN-ReLU-conv3x3, with a 1x1/2 conv shortcut) -> BN-ReLU -> 1x1 conv to 64 channels.
The last 1x1 conv (not in DroNet, whose dense layer steers a drone) gives the 256-d descriptor
64 x 2 x 2 of a 64x64 input.
"""
from __future__ import annotations

import torch
from torch import nn

from zoo.models.backbones.base import Backbone
from zoo.registry import BACKBONES


class ResidualBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int = 2):
        super().__init__()
        self.body = nn.Sequential(
            nn.BatchNorm2d(cin), nn.ReLU(inplace=True), nn.Conv2d(cin, cout, 3, stride, padding=1),
            nn.BatchNorm2d(cout), nn.ReLU(inplace=True), nn.Conv2d(cout, cout, 3, padding=1))
        self.shortcut = nn.Conv2d(cin, cout, 1, stride)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x) + self.shortcut(x)


@BACKBONES.register("resnet8")
class ResNet8(Backbone):
    fp32_backend = "onnxruntime"  # 1.7x the torch graph's descriptors/s on a 2-core AMD EPYC (docs/results.md)

    def __init__(self, in_channels: int = 2, out_channels: int = 64, patch_size: int = 64):
        super().__init__(in_channels, patch_size)
        self.trunk = nn.Sequential(
            nn.Conv2d(in_channels, 32, 5, stride=2, padding=2), nn.MaxPool2d(3, stride=2, padding=1),
            ResidualBlock(32, 32), ResidualBlock(32, 64), ResidualBlock(64, 128),
            nn.BatchNorm2d(128), nn.ReLU(inplace=True))
        self.last = nn.Conv2d(128, out_channels, 1)
