"""Handcrafted baselines on the same keypoints and radius as the patches: FPFH (Open3D), SHOT and 3DSC
(written here after PCL's definitions, compiled and parallel over keypoints)."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from zoo.handcrafted.fpfh import fpfh
from zoo.handcrafted.shape_context import shape_context_3d
from zoo.handcrafted.shot import shot

DESCRIPTORS: dict[str, tuple[Callable[[np.ndarray, np.ndarray, float], np.ndarray], int]] = {
    "fpfh": (fpfh, 33), "shot": (shot, 352), "3dsc": (shape_context_3d, 1980)}
