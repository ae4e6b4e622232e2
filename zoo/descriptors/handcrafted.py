"""`HandcraftedDescriptor`: FPFH, SHOT or 3DSC behind the `Descriptor` interface. Scores are minus the
Euclidean distance; `match` finds exact nearest neighbours over all pairs."""
from __future__ import annotations

import numpy as np
import torch

from datamodules.errors import DataError
from datamodules.keypoints import KeypointParams, keypoint_params
from datamodules.patches import PatchExtractor, PatchParams
from zoo.descriptors.base import Descriptor
from zoo.descriptors.matching import Pairwise, euclidean
from zoo.registry import HANDCRAFTED


class HandcraftedDescriptor(Descriptor, kind="handcrafted"):
    """A registered handcrafted method at a fixed neighbourhood radius."""

    def __init__(self, method: str, radius: float = 1.6, keypoints: KeypointParams | dict | None = None):
        """`radius`: the neighbourhood radius (the patches' cube edge, as in the paper's tables);
        `keypoints`: how `describe(scan)` samples keypoints (min_points counted in a cube of edge `radius`)."""
        self.fn = HANDCRAFTED.get(method, "handcrafted")
        if not radius > 0:
            raise DataError(f"handcrafted {method}: radius={radius}; must be > 0 (m)")
        self.method, self.radius = method, float(radius)
        self.size = HANDCRAFTED.info(method)["size"]
        self.name = method.upper()
        self.identity = f"{self.name}(radius={self.radius:g})"
        self.keypoint_params = keypoint_params(keypoints)
        self.sampling_patch = PatchParams(cube_size=self.radius)

    def _describe(self, extractor: PatchExtractor, keypoints: np.ndarray) -> np.ndarray:
        return self.fn(extractor.points, keypoints, self.radius)

    def _score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return -torch.linalg.vector_norm(a - b, dim=1)

    @property
    def pairwise(self) -> Pairwise:
        return euclidean
