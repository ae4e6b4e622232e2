"""`LearnedDescriptor`: a trained checkpoint behind the `Descriptor` interface.

`describe` cuts the checkpoint's own patches (its recorded patch definition and channels) around the
keypoints of a scan in one batched pass and embeds them in batches through the model's inference graph
(`zoo.descriptors.inference`: BatchNorm folded, channels_last; optionally compiled), in bf16 where the CPU trainer
would use it (`cpu_precision`), fp32 otherwise. Scores: the head's (metric: logit difference; hinge: minus the
distance), in fp32 for aligned rows (`score`, what the evaluation uses: no rounding ties); `match` runs
the head's all-pairs scores block by block in the descriptor's precision (bf16 is ~3x faster there).
"""
from __future__ import annotations

import hashlib
import warnings
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import torch

from datamodules.errors import DataError
from datamodules.extraction import EXTRACTION_VERSION
from datamodules.keypoints import KeypointParams, keypoint_params
from datamodules.patches import PatchExtractor, PatchParams, decode
from zoo.descriptors.base import Descriptor
from zoo.descriptors.inference import CPU_BATCH, GPU_BATCH, CompiledGraph, inference_graph
from zoo.descriptors.matching import Pairwise
from zoo.descriptors.pretrained import is_pretrained, load_pretrained
from zoo.models.checkpoints import default_data_info, load_module, resolve_checkpoint
from zoo.models.module import DescriptorModule
from zoo.models.precision import cpu_precision


class LearnedDescriptor(Descriptor, kind="learned"):
    """A trained `DescriptorModule` with the patch definition and sampling its checkpoint records."""

    def __init__(self, module: DescriptorModule, identity: str, device: str | None = None, batch: int | None = None,
                 precision: str | None = None, keypoints: KeypointParams | dict | None = None,
                 compile: bool = False):
        """`precision`: 'bf16' or 'fp32'; default bf16 on CPUs with bfloat16 units and on GPUs.
        `batch`: patches per network call (default 64 on a CPU, 1024 on a GPU).
        `keypoints`: fields of the recorded keypoint sampling to override (or a whole `KeypointParams`).
        `compile`: run the inference graph through `torch.compile` (a few seconds once, then faster)."""
        self.device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        self.module = module.eval().to(self.device)
        if precision is None:
            precision = "bf16" if self.device.type == "cuda" or cpu_precision() == "bf16-mixed" else "fp32"
        if precision not in ("bf16", "fp32"):
            raise DataError(f"precision={precision!r}: use 'bf16' or 'fp32'")
        self.precision = precision
        self.batch = batch or (CPU_BATCH if self.device.type == "cpu" else GPU_BATCH)
        self.dtype = torch.bfloat16 if precision == "bf16" else torch.float32
        graph = inference_graph(self.module, self.dtype)
        self.graph = CompiledGraph(graph, self.batch) if compile else graph
        data = module.hparams.data or default_data_info(module.hparams.channels)
        if data.get("extraction_version", EXTRACTION_VERSION) != EXTRACTION_VERSION:
            warnings.warn(f"{identity}: trained on patches of extraction version {data['extraction_version']}, "
                          f"this code cuts version {EXTRACTION_VERSION} (see datamodules/extraction.py); "
                          "retrain it for reliable descriptors", stacklevel=3)
        self.data = data
        self.patch = PatchParams(**data["patch"])
        self.sampling_patch = self.patch
        self.keypoint_params = keypoint_params(keypoints, data["keypoints"])
        self.channels = tuple(data["channels"])
        self.name, self.size, self.identity = module.name, module.descriptor_size, identity
        if not module.head.distance_score:
            self.match_block = 64  # 64 x 64 pairs through the head at a time: fastest on a 2-core CPU (zoo.bench api)
            self.exact_matching = False  # all pairs through the metric are minutes for two whole scans

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str | None = None, **kwargs) -> LearnedDescriptor:
        """A `.ckpt` as `resolve_checkpoint` finds it, or a shipped model named `pretrained:NAME`."""
        if is_pretrained(path):
            module, tag = load_pretrained(str(path))
            return cls(module, f"{module.name}@{tag}", device, **kwargs)
        path = resolve_checkpoint(path)
        module = load_module(path)
        digest = hashlib.sha1(path.read_bytes()).hexdigest()[:12]
        return cls(module, f"{module.name}@{digest}", device, **kwargs)

    def autocast(self):
        """bf16 autocast, or nothing in fp32."""
        if self.precision == "bf16":
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return nullcontext()

    def embed_codes(self, codes: np.ndarray) -> np.ndarray:
        """uint8 patches (K, 2 x scales, R, R) as the extractor writes them -> (K, size) float32 descriptors."""
        out = np.empty((len(codes), self.size), np.float32)
        with torch.no_grad():
            for i in range(0, len(codes), self.batch):
                x = torch.from_numpy(decode(codes[i:i + self.batch], self.channels)).to(self.device, self.dtype)
                out[i:i + len(x)] = self.graph(x.contiguous(memory_format=torch.channels_last)).float().cpu().numpy()
        return out

    def patches(self, points: np.ndarray, intensity: np.ndarray, keypoints: np.ndarray) -> np.ndarray:
        """uint8 patches (K, 2 x scales, R, R) of the keypoints, with this checkpoint's patch definition."""
        return PatchExtractor(points, intensity, self.patch).patches(keypoints)[0]

    def _describe(self, points: np.ndarray, intensity: np.ndarray, keypoints: np.ndarray) -> np.ndarray:
        return self.embed_codes(self.patches(points, intensity, keypoints))

    def _score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.module.head.score(a.to(self.device), b.to(self.device)).cpu()

    def _pair_scores(self, a: torch.Tensor, b: torch.Tensor, ia: torch.Tensor, ib: torch.Tensor) -> torch.Tensor:
        with self.autocast():
            device = self.device
            return self.module.head.pair_scores(a.to(device), b.to(device), ia.to(device), ib.to(device)).float().cpu()

    @property
    def pairwise(self) -> Pairwise:
        head = self.module.head

        def scores(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
            with self.autocast():
                return head.pairwise(a.to(self.device), b.to(self.device)).float().cpu()

        return scores
