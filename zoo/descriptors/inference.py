"""The inference graph of a descriptor model: what `LearnedDescriptor` runs to embed patches.

The eval-mode embedding (backbone, then the head's `embed`) traced by torch.fx with every BatchNorm that
follows a convolution or linear layer folded into its weights, stored channels_last, its weights cast to
bf16 where the descriptor runs in bf16 (no per-call casts, as autocast makes), and optionally compiled by
`torch.compile` (Inductor with frozen weights, which fuses the ReLUs, pools and concatenations around the
oneDNN convolutions). Batches of 64 patches keep a DenseNet's 64x64x16 activations in the CPU's cache,
where batches of 1024 spill to memory (`python -m zoo.bench 'suites=[inference]'` shows each step's gain).
"""
from __future__ import annotations

import copy
import warnings

import torch
from torch import nn
from torch._dynamo.exc import BackendCompilerFailed
from torch.fx.experimental.optimization import fuse

from zoo.models.module import DescriptorModule

CPU_BATCH = 64  # patches per network call on a CPU: fastest for DenseNet on a 2-core Xeon (zoo.bench inference)
GPU_BATCH = 1024


class Embedder(nn.Module):
    """Patches (B, C, R, R) -> descriptors (B, size): `DescriptorModule.embed` as one traceable module."""

    def __init__(self, module: DescriptorModule):
        super().__init__()
        self.trunk, self.last, self.head = module.backbone.trunk, module.backbone.last, module.head

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head.embed(self.last(self.trunk(x)))


def inference_graph(module: DescriptorModule, dtype: torch.dtype = torch.float32) -> nn.Module:
    """A folded, channels_last copy of the module's embedding in `dtype` (the module is left as it is)."""
    embedder = Embedder(copy.deepcopy(module).eval())
    return fuse(embedder).to(memory_format=torch.channels_last, dtype=dtype)


class CompiledGraph:
    """`torch.compile` of an inference graph for batches of exactly `batch` patches (shorter ones are
    padded, so the graph compiles once); where the first call's compilation fails (no C++ compiler, say),
    it warns and runs the graph uncompiled."""

    def __init__(self, graph: nn.Module, batch: int):
        self.graph, self.batch = graph, batch
        self.compiled = torch.compile(graph, dynamic=False, options={"freezing": True})
        self.ready = False

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        n = len(x)
        if n > self.batch:
            raise ValueError(f"CompiledGraph: {n} patches in one call; at most batch={self.batch}")
        x = torch.cat([x, x.new_zeros(self.batch - n, *x.shape[1:])]) if n < self.batch else x
        x = x.contiguous(memory_format=torch.channels_last)
        if self.ready:
            return self.compiled(x)[:n]
        try:
            out = self.compiled(x)
        except BackendCompilerFailed as error:
            warnings.warn(f"torch.compile failed ({error}); running the inference graph uncompiled", stacklevel=2)
            self.compiled = self.graph
            out = self.graph(x)
        self.ready = True
        return out[:n]
