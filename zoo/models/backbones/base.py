"""`Backbone`: trunk + last conv layer, with the shapes heads need to know."""
from __future__ import annotations

import torch
from torch import nn


class Backbone(nn.Module):
    """x (B, in_channels, 64, 64) -> descriptor (B, descriptor_size) = flatten(last(trunk(x)))."""

    trunk: nn.Module
    last: nn.Module
    towers: int = 1  # separate networks side by side (zoo/models/backbones/towers.py)
    compiles: bool = True  # whether torch.compile speeds up its training steps (`DescriptorModule.compile_training`)
    fp32_backend: str = "torch"  # its fastest inference backend on a CPU without bfloat16 units (zoo.bench inference)

    @property
    def name(self) -> str:
        return type(self).__name__

    def __init__(self, in_channels: int, patch_size: int = 64):
        super().__init__()
        self.in_channels, self.patch_size = in_channels, patch_size

    def _shape(self, module: nn.Module, x: torch.Tensor) -> torch.Size:
        with torch.no_grad():
            return module.eval()(x).shape[1:]

    def shapes(self) -> tuple[int, int]:
        """(trunk feature size, descriptor size), both flattened."""
        x = torch.zeros(1, self.in_channels, self.patch_size, self.patch_size)
        training = self.training
        trunk = self._shape(self.trunk, x)
        desc = self._shape(nn.Sequential(self.trunk, self.last), x)
        self.train(training)
        return int(trunk.numel()), int(desc.numel())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.last(self.trunk(x)).flatten(1)
