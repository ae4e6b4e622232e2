"""`LearnedDescriptor`: a trained checkpoint behind the `Descriptor` interface.

`describe` cuts the checkpoint's own patches (its recorded patch definition and channels) around the
keypoints of a scan in one batched pass and embeds them in batches through the model's inference graph
(`zoo.descriptors.inference`: BatchNorm folded, channels_last; optionally compiled, or run by ONNX Runtime) as
this machine's plan says: bf16 where the CPU trainer would use it (`cpu_precision`), else fp32 on one
single-threaded worker per core. Scores: the head's (metric: logit difference; hinge: minus the
distance), in fp32 for aligned rows (`score`, what the evaluation uses: no rounding ties); `match` runs
the head's all-pairs scores block by block in the descriptor's precision (bf16 is ~3x faster there).
"""
from __future__ import annotations

import hashlib
import warnings
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from datamodules.extraction import EXTRACTION_VERSION
from datamodules.keypoints import KeypointParams, keypoint_params
from datamodules.patches import PatchExtractor, PatchParams, decode
from zoo.descriptors.base import Descriptor
from zoo.descriptors.inference import CompiledGraph, Workers, inference_graph, inference_plan
from zoo.descriptors.matching import Pairwise
from zoo.descriptors.onnx import onnx_graph
from zoo.descriptors.pretrained import is_pretrained, load_pretrained
from zoo.models.checkpoints import default_data_info, load_module, resolve_checkpoint
from zoo.models.module import DescriptorModule


class LearnedDescriptor(Descriptor, kind="learned"):
    """A trained `DescriptorModule` with the patch definition and sampling its checkpoint records."""

    def __init__(self, module: DescriptorModule, identity: str, device: str | None = None, batch: int | None = None,
                 precision: str | None = None, keypoints: KeypointParams | dict | None = None,
                 compile: bool = False, workers: int | None = None, backend: str | None = None):
        """`precision`: 'bf16' or 'fp32'; default bf16 on CPUs with bfloat16 units and on GPUs.
        `batch`: patches per network call; `workers`: threads embedding batches side by side, one intra-op
        thread each (defaults: `zoo.descriptors.inference.inference_plan`, this machine's fastest).
        `keypoints`: fields of the recorded keypoint sampling to override (or a whole `KeypointParams`).
        `compile`: run the inference graph through `torch.compile` (a few seconds once, then faster).
        `backend`: 'torch' or 'onnxruntime' (fp32, CPU; the graph exported once and cached); default: the
        backbone's fastest here."""
        self.device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        self.module = module.eval().to(self.device)
        self.plan = inference_plan(self.device, precision, batch, workers, backend, compile,
                                   module.backbone.fp32_backend)
        self.precision, self.batch = self.plan.precision, self.plan.batch
        self.dtype = torch.bfloat16 if self.precision == "bf16" else torch.float32
        graph = inference_graph(self.module, self.dtype)
        size = module.backbone.patch_size
        example = torch.zeros(self.batch, module.hparams.in_channels, size, size, dtype=self.dtype, device=self.device)
        single = self.plan.workers > 1  # each worker's ops on one thread
        if self.plan.backend == "onnxruntime":
            try:
                graph = onnx_graph(graph, example, 1 if single else torch.get_num_threads())
            except Exception as error:  # noqa: BLE001  any export failure: torch still runs the model
                if backend is not None:
                    raise
                warnings.warn(f"{identity}: exporting to ONNX Runtime failed ({error}); running it in torch "
                              "(backend='torch' hides this)", stacklevel=3)
                self.plan = replace(self.plan, backend="torch")
        elif compile:
            graph = CompiledGraph(graph, self.batch, example, single)
        self.graph = graph
        self.workers = Workers(self.plan.workers)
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

        def embed(start: int, stop: int) -> None:
            x = torch.from_numpy(decode(codes[start:stop], self.channels)).to(self.device, self.dtype)
            with torch.no_grad():
                out[start:stop] = self.graph(x.contiguous(memory_format=torch.channels_last)).float().cpu().numpy()

        self.workers.run(embed, len(codes), self.batch)
        return out

    def patches(self, points: np.ndarray, intensity: np.ndarray, keypoints: np.ndarray) -> np.ndarray:
        """uint8 patches (K, 2 x scales, R, R) of the keypoints, with this checkpoint's patch definition."""
        return PatchExtractor(points, intensity, self.patch).patches(keypoints)[0]

    def _describe(self, extractor: PatchExtractor, keypoints: np.ndarray) -> np.ndarray:
        if extractor.params != self.patch:
            extractor = PatchExtractor(extractor.points, extractor.intensity, self.patch, extractor.turns)
        return self.embed_codes(extractor.patches(keypoints)[0])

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
