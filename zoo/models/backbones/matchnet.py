"""MatchNet's feature tower (Han et al., CVPR 2015).

conv7x7(24) pool conv5x5(64) pool conv3x3(96) conv3x3(96) conv3x3(64) pool, ReLU after every conv,
3x3/2 max-pools, then a per-channel BatchNorm of the descriptor (not in Han et al.). Input
(B, C, 64, 64) -> descriptor (B, 4096) = 64 x 8 x 8. Without the BatchNorm the metric head learned
nothing on these patches: the tower, unnormalised and ending in a ReLU, gave descriptors that differed
little from patch to patch (the head's first layer varied by 0.007 across pairs at an rms of 0.49), and
the pair loss stayed at the value of a constant output. DenseNet and ResNet-8 end in a 1x1 conv of
BN-ReLU features. The hinge head replaces `last`, BatchNorm included.
"""
from __future__ import annotations

from torch import nn

from zoo.models.backbones.base import Backbone
from zoo.registry import BACKBONES


@BACKBONES.register("matchnet")
class MatchNet(Backbone):
    compiles = False  # compiled training steps took 1.06-1.11 s against 0.88-0.92 s eager (2-core AMD EPYC)
    fp32_backend = "onnxruntime"  # 1.2x the torch graph's descriptors/s on a 2-core AMD EPYC (docs/results.md)

    def __init__(self, in_channels: int = 2, patch_size: int = 64):
        super().__init__(in_channels, patch_size)

        def conv(cin: int, cout: int, k: int) -> list[nn.Module]:
            return [nn.Conv2d(cin, cout, k, padding=k // 2), nn.ReLU(inplace=True)]

        def pool() -> nn.Module:
            return nn.MaxPool2d(3, stride=2, padding=1)

        self.trunk = nn.Sequential(*conv(in_channels, 24, 7), pool(), *conv(24, 64, 5), pool(),
                                   *conv(64, 96, 3), *conv(96, 96, 3))
        self.last = nn.Sequential(*conv(96, 64, 3), pool(), nn.BatchNorm2d(64))
