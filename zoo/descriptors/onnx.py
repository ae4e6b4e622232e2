"""ONNX export of a torch module, and an inference graph run by ONNX Runtime (`backend='onnxruntime'`).

The export is torch's (`torch.onnx.export`, the torch.export-based exporter, batch dimension dynamic); ONNX
Runtime fuses the convolutions with their BatchNorms and ReLUs itself. A session of one intra-op thread is
called from each of the descriptor's workers (`InferenceSession.run` is thread-safe); one worker gets all
threads. It is the fp32 default of the backbones it runs faster than torch (`Backbone.fp32_backend`:
ResNet-8 and MatchNet on a 2-core AMD EPYC; DenseNet runs faster through torch, docs/results.md).
"""
from __future__ import annotations

import copy
import hashlib
import inspect
import logging
import os
import warnings
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from datamodules.cache import DEFAULT_CACHE, write_bytes
from datamodules.errors import DataError

if TYPE_CHECKING:
    import onnxruntime


def export_onnx(graph: nn.Module, example: tuple[torch.Tensor, ...], path: Path | None = None) -> bytes:
    """`graph` as an ONNX model (its inputs named as `forward`'s arguments, the output 'out', batch dynamic),
    written to `path` where given; the model's bytes."""
    names = list(inspect.signature(graph.forward).parameters)
    batch = torch.export.Dim("batch", min=1)
    loggers = [logging.getLogger(name) for name in ("torch.onnx", "onnx_ir", "onnxscript")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:  # the exporter's progress notes ("torchvision is not installed", initializers merged)
        logger.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():  # torch.export's own deprecations (pytree's LeafSpec), not the caller's
            warnings.simplefilter("ignore", FutureWarning)
            program = torch.onnx.export(graph, example, input_names=names, output_names=["out"],
                                        dynamic_shapes={n: {0: batch} for n in names}, dynamo=True, verbose=False)
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)
    model = program.model_proto.SerializeToString()
    if path is not None:
        Path(path).write_bytes(model)
    return model


def session(model: bytes | Path, threads: int) -> onnxruntime.InferenceSession:
    """An ONNX Runtime CPU session of `threads` intra-op threads, all graph optimisations on."""
    try:
        import onnxruntime
    except ImportError as error:
        raise DataError("backend='onnxruntime' needs ONNX Runtime: pip install onnxruntime "
                        "(or this package's extra: pip install 'lidar-descriptor-zoo[export]')") from error
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = threads
    options.graph_optimization_level = onnxruntime.GraphOptimizationLevel.ORT_ENABLE_ALL
    source = str(model) if isinstance(model, Path) else model
    return onnxruntime.InferenceSession(source, options, providers=["CPUExecutionProvider"])


def cache_dir() -> Path:
    """Where exported graphs are kept: `$ZOO_CACHE_DIR/onnx`, else `~/.cache/lidar_zoo/onnx`."""
    return Path(os.environ.get("ZOO_CACHE_DIR") or DEFAULT_CACHE) / "onnx"


def graph_key(graph: nn.Module, example: torch.Tensor) -> str:
    """A digest of everything the export depends on: torch's version, the graph's code and layers (a stride
    lives in a layer, not in the code), its weights and the input's shape after the batch dimension."""
    versions = " ".join(version(name) for name in ("torch", "onnx", "onnxscript"))
    digest = hashlib.sha1(f"{versions} {graph.code if hasattr(graph, 'code') else ''} {graph!r} "
                          f"{tuple(example.shape[1:])}".encode())
    for name, tensor in graph.state_dict().items():
        digest.update(name.encode())
        digest.update(tensor.detach().float().contiguous().numpy().tobytes())
    return digest.hexdigest()[:20]


def cached_session(path: Path, threads: int) -> onnxruntime.InferenceSession | None:
    """A session of the exported graph at `path`; None where there is none or ONNX Runtime cannot load it."""
    if not path.is_file():
        return None
    try:
        return session(path, threads)
    except DataError:  # no ONNX Runtime at all
        raise
    except Exception:  # noqa: BLE001  onnxruntime's own errors for a damaged file (InvalidProtobuf, Fail, ...)
        return None


class OnnxGraph:
    """An ONNX Runtime session as an inference graph: patches (B, C, R, R) -> descriptors (B, size)."""

    def __init__(self, session: onnxruntime.InferenceSession):
        self.session, self.input = session, session.get_inputs()[0].name

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        x = np.ascontiguousarray(x.float().numpy())
        return torch.from_numpy(self.session.run(None, {self.input: x})[0])


def onnx_graph(graph: nn.Module, example: torch.Tensor, threads: int) -> OnnxGraph:
    """The fp32 torch inference `graph` run by ONNX Runtime on `threads` intra-op threads. The export (seconds)
    is cached by `graph_key` in `cache_dir()`, written atomically; a cached file that ONNX Runtime cannot load
    is exported again."""
    graph = copy.deepcopy(graph).float().to(memory_format=torch.contiguous_format).eval()  # what ONNX describes
    example = example.float().contiguous()
    path = cache_dir() / f"{graph_key(graph, example)}.onnx"
    ort = cached_session(path, threads)
    if ort is None:
        model = export_onnx(graph, (example.new_zeros(2, *example.shape[1:]),))  # batch dynamic from 2
        ort = session(model, threads)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_bytes(path, model)
        except OSError as error:
            warnings.warn(f"could not cache the ONNX export in {path.parent} ({error}); it is exported again "
                          "at the next load (set ZOO_CACHE_DIR to a writable folder)", stacklevel=3)
    return OnnxGraph(ort)
