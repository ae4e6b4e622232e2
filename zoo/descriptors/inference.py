"""The inference graph of a descriptor model, and how `LearnedDescriptor` runs it on a CPU or GPU.

The graph: the eval-mode embedding (backbone, then the head's `embed`) traced by torch.fx with every
BatchNorm that follows a convolution or linear layer folded into its weights, stored channels_last, its
weights cast to bf16 where the descriptor runs in bf16 (no per-call casts, as autocast makes), optionally
compiled by `torch.compile` (Inductor with frozen weights, which fuses the ReLUs, pools and concatenations
around the oneDNN convolutions) or exported to ONNX Runtime (`zoo.descriptors.onnx`).

The plan (`inference_plan`): precision, patches per network call and workers, chosen per CPU as
`python -m zoo.bench 'suites=[inference]'` measured them, each overridable:
- bfloat16 units (AMX Xeon): bf16, batches of 64 patches, one worker whose convolutions use every thread.
- no bfloat16 units (AVX2, e.g. AMD EPYC): fp32, batches of 32, and one single-threaded worker per thread,
  each embedding its own batches: each core keeps its own activations in cache and the small convolutions
  pay no barrier between threads (on a 2-core EPYC 1.5-1.7x the rate of batches of 64 on one worker).
- a GPU: bf16, batches of 1024, one worker.
The backend is torch, except for fp32 on a CPU where the backbone runs faster through ONNX Runtime
(`Backbone.fp32_backend`: ResNet-8 and MatchNet) and it is installed.
"""
from __future__ import annotations

import copy
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from functools import cache
from importlib.util import find_spec

import torch
from torch import nn
from torch._dynamo.exc import BackendCompilerFailed
from torch.fx.experimental.optimization import fuse

from datamodules.errors import DataError
from zoo.models.module import DescriptorModule
from zoo.models.precision import cpu_precision

BACKENDS = ("torch", "onnxruntime")


def onnx_installed() -> bool:
    """Whether ONNX Runtime and what torch's ONNX exporter needs (onnx, onnxscript) are installed."""
    return all(find_spec(name) for name in ("onnxruntime", "onnx", "onnxscript"))


@dataclass(frozen=True)
class Plan:
    """How the network runs: `precision` 'bf16' | 'fp32', `batch` patches per call, `workers` threads that
    each embed their own batches (one intra-op thread each where more than one), `backend` 'torch' |
    'onnxruntime', `compile` through `torch.compile` (torch only)."""

    precision: str
    batch: int
    workers: int
    backend: str = "torch"
    compile: bool = False


def inference_plan(device: torch.device, precision: str | None = None, batch: int | None = None,
                   workers: int | None = None, backend: str | None = None, compile: bool = False,
                   fp32_backend: str = "torch") -> Plan:
    """This machine's fastest plan (module docstring), with the given fields in its place; `fp32_backend`: the
    model's fastest backend for fp32 on a CPU (`Backbone.fp32_backend`), taken where it is installed and
    neither bf16 nor `compile` is asked for."""
    bf16_cpu = device.type == "cpu" and cpu_precision() == "bf16-mixed"  # a CPU with bfloat16 units
    if backend is None:
        fp32 = device.type == "cpu" and precision != "bf16" and not bf16_cpu
        backend = fp32_backend if fp32 and not compile and onnx_installed() else "torch"
    if backend not in BACKENDS:
        raise DataError(f"backend={backend!r}: choose from {', '.join(BACKENDS)}")
    if backend == "onnxruntime" and not onnx_installed():
        raise DataError("backend='onnxruntime' needs ONNX Runtime and torch's ONNX exporter: "
                        "pip install onnxruntime onnx onnxscript (this package's extra: pip install '.[export]')")
    if device.type == "cpu":
        bf16 = bf16_cpu and backend == "torch"
        auto = Plan("bf16", 64, 1) if bf16 else Plan("fp32", 32, torch.get_num_threads())
    else:
        if backend != "torch" or (workers or 1) > 1:
            raise DataError(f"backend={backend!r}, workers={workers}: ONNX Runtime and workers run on a CPU; on "
                            f"{device} leave both out (or load with device='cpu')")
        auto = Plan("bf16", 1024, 1)
    precision = precision or auto.precision
    if precision not in ("bf16", "fp32"):
        raise DataError(f"precision={precision!r}: use 'bf16' or 'fp32'")
    if backend == "onnxruntime" and precision != "fp32":
        raise DataError(f"backend='onnxruntime' runs fp32, not precision={precision!r}")
    if backend == "onnxruntime" and compile:
        raise DataError("backend='onnxruntime' is not compiled by torch: drop compile=True, or use backend='torch'")
    if device.type == "cpu" and precision == "bf16" and auto.precision != "bf16" and backend == "torch":
        warnings.warn("precision='bf16' on a CPU without bfloat16 units is emulated: several times slower than "
                      "fp32 (leave precision out for this CPU's best)", stacklevel=3)
    plan = Plan(precision, auto.batch if batch is None else batch, auto.workers if workers is None else workers,
                backend, compile)
    if plan.batch < 1 or plan.workers < 1:
        raise DataError(f"batch={plan.batch}, workers={plan.workers}: both must be >= 1")
    return plan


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


@contextmanager
def single_threaded() -> Iterator[None]:
    """torch ops of this thread on one intra-op thread inside the block; the process's count restored after."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


class CompiledGraph:
    """`torch.compile` of an inference graph for batches of exactly `batch` patches (shorter ones are
    padded, so the graph compiles once), compiled on the first call, or at once for an `example` input
    (single-threaded where `single`, for single-threaded workers); where compilation fails (no C++ compiler,
    say), it warns and runs the graph uncompiled."""

    def __init__(self, graph: nn.Module, batch: int, example: torch.Tensor | None = None, single: bool = False):
        self.graph, self.batch = graph, batch
        self.compiled = torch.compile(graph, dynamic=False, options={"freezing": True})
        self.ready = False
        if example is not None:
            with torch.no_grad(), single_threaded() if single else nullcontext():
                self(example)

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


@cache
def _pool(count: int) -> ThreadPoolExecutor:
    """One pool of `count` threads for every descriptor of this process."""
    return ThreadPoolExecutor(count, thread_name_prefix="describe")


class Workers:
    """`run(task, n, size)` calls `task(start, stop)` for each consecutive chunk of `size` of 0..n: on `count`
    threads of one intra-op thread each (torch and ONNX Runtime release the GIL inside their ops; chunks go to
    whichever thread is free), or in the caller's thread, with all of its intra-op threads, for one worker."""

    def __init__(self, count: int):
        self.pool = _pool(count) if count > 1 else None

    def run(self, task: Callable[[int, int], None], n: int, size: int) -> None:
        chunks = [(start, min(start + size, n)) for start in range(0, n, size)]
        if self.pool is None or len(chunks) < 2:
            for chunk in chunks:
                task(*chunk)
            return

        def single(chunk: tuple[int, int]) -> None:
            if torch.get_num_threads() != 1:  # once per pool thread: setting it also drops oneDNN's primitive cache
                torch.set_num_threads(1)  # this thread's ops on one thread: the workers share the cores
            task(*chunk)

        threads = torch.get_num_threads()
        try:
            list(self.pool.map(single, chunks))
        finally:
            torch.set_num_threads(threads)  # the count that new threads take, as the caller had it
