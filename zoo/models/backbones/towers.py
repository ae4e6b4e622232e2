"""One tower per scale: a patch of several scales (`data.patch.scales`) seen by a backbone of its own at
each cube edge, their features side by side.

A patch of S scales holds S equal channel groups (scale-major: the channels of the first scale, then of the
second, ...). `Towers` runs each group through its own copy of the `tower` backbone (a backbone config, as
in `conf/backbone/`) and concatenates the towers' trunk features and descriptors along the channels:
(B, C, 64, 64) -> (B, S x the tower's descriptor size), tower-major. Where one backbone over all channels
mixes the scales from its first conv, here each cube edge keeps features of its own up to the head, as the
single-scale models of an ensemble do, but trained jointly; with `head=towers` (`zoo.models.heads.towers`) each
tower also has a head and a loss of its own.
"""
from __future__ import annotations

import torch
from torch import nn

from datamodules.errors import DataError
from zoo.models.backbones.base import Backbone
from zoo.models.groups import per_group
from zoo.registry import BACKBONES


class PerGroup(nn.Module):
    """`per_group` of one module per channel group."""

    def __init__(self, parts: list[nn.Module]):
        super().__init__()
        self.parts = nn.ModuleList(parts)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return per_group(self.parts, x)


@BACKBONES.register("towers", receives=("scales",))
class Towers(Backbone):
    """`scales` towers (the model passes the patch's scale count), `trunk` and `last` each a `PerGroup`."""

    def __init__(self, in_channels: int = 4, scales: int = 2, tower: dict | None = None, patch_size: int = 64):
        super().__init__(in_channels, patch_size)
        if scales < 2:
            raise DataError(f"backbone=towers: one tower per scale of data.patch.scales, but the patch has {scales} "
                            "scale; give two or more, e.g. backbone=towers 'data.patch.scales=[1,1.5]', or use a "
                            "single backbone (backbone=densenet)")
        if in_channels % scales:
            raise DataError(f"backbone=towers: {in_channels} input channels do not split into {scales} scales")
        nets = BACKBONES.build_copies(tower, "backbone.tower", scales, "towers", "densenet",
                                      in_channels=in_channels // scales, patch_size=patch_size)
        self.towers, self.tower_name, self.compiles = scales, nets[0].name, nets[0].compiles
        self.fp32_backend = nets[0].fp32_backend
        self.trunk = PerGroup([net.trunk for net in nets])
        self.last = PerGroup([net.last for net in nets])

    @property
    def name(self) -> str:
        return f"Towers[{self.tower_name}]"
