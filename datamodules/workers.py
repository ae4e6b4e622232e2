"""DataLoader workers that yield the CPU to training (config key `data.worker_nice`), and the loaders built with them.

On a CPU the workers' reading, decoding and augmenting compete with the network's threads, and a parallel
operation waits for its slowest thread: a worker that takes a core stalls the whole step. Workers at a
lower scheduling priority run in the time training leaves (its single-threaded stretches, the waits),
their batches queued ahead (`prefetch_factor`); when the queue runs dry, training waits and they run.
"""
from __future__ import annotations

import functools
import os
from collections.abc import Callable

from lightning.fabric.utilities.seed import pl_worker_init_function
from torch.utils.data import DataLoader, Dataset

from datamodules.errors import DataError


def check_nice(nice: int) -> int:
    """`data.worker_nice` must be an integer in [0, 19] (a niceness only root could lower)."""
    if isinstance(nice, bool) or not isinstance(nice, int) or not 0 <= nice <= 19:
        raise DataError(f"data.worker_nice={nice!r}: give an integer from 0 (the workers as training) to 19")
    return nice


def loader(dataset: Dataset, num_workers: int, nice: int, *, persistent: bool = True, **options) -> DataLoader:
    """A DataLoader of `num_workers` workers at `nice` lower priority, kept across epochs if `persistent` (unlike
    DataLoader's default; never without workers). `options`: the rest of DataLoader's arguments."""
    return DataLoader(dataset, num_workers=num_workers, persistent_workers=persistent and num_workers > 0,
                      worker_init_fn=worker_init(nice), **options)


def worker_init(nice: int) -> Callable[[int], None] | None:
    """A DataLoader `worker_init_fn` that raises each worker's niceness by `nice` (0: None, the workers keep training's priority)."""
    return functools.partial(_lower_priority, nice) if nice else None


def _lower_priority(nice: int, worker_id: int) -> None:
    if int(os.environ.get("PL_SEED_WORKERS", 0)):  # seed_everything(workers=True): what Lightning would add
        pl_worker_init_function(worker_id)
    if hasattr(os, "nice"):  # not on Windows: workers there keep training's priority
        os.nice(nice)
