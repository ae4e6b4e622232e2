"""Training-time augmentation of decoded patches (config key `data.augment`), for the variation real
scans have and the simulator lacks. Each of a training item's four patches gets its own draw:

- `dropout`: up to this share of the occupied voxels is emptied (missing returns, sparser rings);
- `range_noise`: Gaussian noise of this standard deviation (m) on every occupied depth value;
- `intensity_gain`: intensities scaled by a gain in [1 - g, 1 + g] (calibration differs by sensor);
- `jitter`: the keypoint moved by up to this distance (m) along each patch axis: the image shifted by
  whole voxels along right and up (uncovered voxels empty), the depth values offset along depth.

A patch of several scales (`data.patch.scales`) is one keypoint seen at several cube edges, so its scales
share the keypoint's move (the shift in metres, rounded to each scale's voxels, and the depth offset) and
the intensity gain; dropout and range noise are drawn per scale.

The defaults are the training recipe (`conf/data/_base.yaml`; on the shared real drive they lowered the
FPR95 of the default model); all zero leaves patches untouched. Values stay in [0, 1]; empty voxels stay
`EMPTY`.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from datamodules.errors import DataError
from datamodules.patches import EMPTY


@dataclass(frozen=True)
class AugmentParams:
    """Config key `data.augment`; see the module docstring."""

    dropout: float = 0.3
    range_noise: float = 0.02
    intensity_gain: float = 0.2
    jitter: float = 0.05

    def __post_init__(self) -> None:
        if not 0 <= self.dropout < 1:
            raise DataError(f"data.augment.dropout={self.dropout}: must be in [0, 1)")
        for key in ("range_noise", "intensity_gain", "jitter"):
            if not getattr(self, key) >= 0:
                raise DataError(f"data.augment.{key}={getattr(self, key)}: must be >= 0")
        if self.intensity_gain >= 1:
            raise DataError(f"data.augment.intensity_gain={self.intensity_gain}: must be < 1 (gains stay positive)")

    @property
    def active(self) -> bool:
        return any((self.dropout, self.range_noise, self.intensity_gain, self.jitter))


def augment(patches: torch.Tensor, channels: tuple[str, ...], params: AugmentParams, cubes: tuple[float, ...]
            ) -> torch.Tensor:
    """`patches` (N, len(channels) x len(cubes), R, R) decoded, with `channels` at each of the scales of
    cube edge `cubes` (m), augmented per patch (a new tensor). The shared draws are made at the first scale."""
    n, _, r, _ = patches.shape
    out = patches.clone()
    for s, cube in enumerate(cubes):
        first = s * len(channels)
        scale = out[:, first:first + len(channels)]
        if params.jitter:
            if s == 0:
                most = int(params.jitter / cube * r)  # whole voxels
                shift = torch.randint(-most, most + 1, (n, 2))
            scale = _shift(scale, torch.round(shift * (cubes[0] / cube)).long())
        occupied = scale[:, :1] != EMPTY  # every channel of a voxel is empty or none is
        if params.dropout:
            keep = torch.rand(n, 1, r, r) >= torch.rand(n, 1, 1, 1) * params.dropout
            occupied = occupied & keep
        for c, name in enumerate(channels):
            values = scale[:, c:c + 1]
            if name == "depth" and (params.range_noise or params.jitter):
                if s == 0:
                    offset = (torch.rand(n, 1, 1, 1) * 2 - 1) * params.jitter
                values = values + (offset + torch.randn_like(values) * params.range_noise) / cube
            if name == "intensity" and params.intensity_gain:
                if s == 0:
                    gain = 1 + (torch.rand(n, 1, 1, 1) * 2 - 1) * params.intensity_gain
                values = values * gain
            out[:, first + c:first + c + 1] = torch.where(occupied, values.clamp(0, 1), EMPTY)
    return out


def _shift(x: torch.Tensor, shift: torch.Tensor) -> torch.Tensor:
    """Each image of `x` (N, C, R, R) moved by `shift` (N, 2) voxels (rows, columns), `EMPTY` where uncovered:
    one gather from the images padded by the largest shift (at most R: any longer one uncovers the whole image)."""
    n, c, r, _ = x.shape
    shift = shift.clamp(-r, r)
    most = int(shift.abs().max()) if n else 0
    width = r + 2 * most
    padded = F.pad(x, (most,) * 4, value=EMPTY).flatten(2)
    grid = (torch.arange(r)[:, None] * width + torch.arange(r)).flatten()  # target voxel -> padded, unshifted
    start = (most - shift[:, 0]) * width + (most - shift[:, 1])
    return padded.gather(2, (start[:, None] + grid)[:, None].expand(n, c, r * r)).view(n, c, r, r)
