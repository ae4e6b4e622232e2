"""The paper's DenseNet tower: the smallest of the three backbones.

conv3x3(16) -> conv3x3(16) -> avg-pool -> dense block -> avg-pool -> dense block -> avg-pool ->
1x1 bottleneck conv to 4 channels. A dense block has 2 layers of BN-ReLU-conv3x3 (growth rate 4,
dropout), each layer's output concatenated to its input. Input (B, C, 64, 64) -> descriptor (B, 256).

`stem_stride=2` (not in the paper) runs the second conv3x3 at stride 2 in place of the first avg-pool: the
full-resolution 16 -> 16 convolution, ~70 % of the tower's FLOPs, costs a quarter, the tower about half.
"""
from __future__ import annotations

import torch
from torch import nn

from datamodules.errors import DataError
from zoo.models.backbones.base import Backbone
from zoo.registry import BACKBONES


class DenseLayer(nn.Module):
    def __init__(self, channels: int, growth_rate: int, dropout: float):
        super().__init__()
        self.body = nn.Sequential(nn.BatchNorm2d(channels), nn.ReLU(inplace=True),
                                  nn.Conv2d(channels, growth_rate, 3, padding=1, bias=False), nn.Dropout2d(dropout))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([x, self.body(x)], dim=1)


def dense_block(channels: int, layers: int, growth_rate: int, dropout: float) -> nn.Sequential:
    return nn.Sequential(*[DenseLayer(channels + i * growth_rate, growth_rate, dropout) for i in range(layers)])


@BACKBONES.register("densenet")
class DenseNet(Backbone):
    def __init__(self, in_channels: int = 2, stem_channels: int = 16, growth_rate: int = 4, block_layers: int = 2,
                 bottleneck_channels: int = 4, dropout: float = 0.2, stem_stride: int = 1, patch_size: int = 64):
        super().__init__(in_channels, patch_size)
        if stem_stride not in (1, 2):
            raise DataError(f"backbone.stem_stride={stem_stride}: 1 (the paper's tower) or 2")
        c1 = stem_channels + block_layers * growth_rate
        c2 = c1 + block_layers * growth_rate
        self.trunk = nn.Sequential(
            nn.Conv2d(in_channels, stem_channels, 3, padding=1, bias=False), nn.BatchNorm2d(stem_channels),
            nn.ReLU(inplace=True),
            nn.Conv2d(stem_channels, stem_channels, 3, stride=stem_stride, padding=1, bias=False),
            nn.BatchNorm2d(stem_channels), nn.ReLU(inplace=True),
            nn.AvgPool2d(2) if stem_stride == 1 else nn.Identity(),
            dense_block(stem_channels, block_layers, growth_rate, dropout), nn.AvgPool2d(2),
            dense_block(c1, block_layers, growth_rate, dropout), nn.AvgPool2d(2),
            nn.BatchNorm2d(c2), nn.ReLU(inplace=True))
        self.last = nn.Conv2d(c2, bottleneck_channels, 1)
