"""Channel groups: the scales of a multi-scale patch, one function (a tower, a head) each."""
from __future__ import annotations

from collections.abc import Callable, Sequence

import torch


def per_group(functions: Sequence[Callable[[torch.Tensor], torch.Tensor]], x: torch.Tensor) -> torch.Tensor:
    """Splits the channels of x into len(functions) equal groups, one function each; concatenates their
    outputs along the channels."""
    groups = x.chunk(len(functions), dim=1)  # indexed, not zipped: torch.fx traces it (zoo/descriptors/inference.py)
    return torch.cat([f(groups[i]) for i, f in enumerate(functions)], dim=1)
