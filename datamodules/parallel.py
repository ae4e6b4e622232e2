"""Extraction of many sequences at once: each cache part (one sequence) is a job that a process of a
pool builds its sequence for, extracts and writes atomically, so a killed run keeps every finished part
and no half-written one. Jobs give byte-identical parts whichever process runs them."""
from __future__ import annotations

import functools
import multiprocessing
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numba
from tqdm import tqdm

from datamodules.cache import save_arrays
from datamodules.extraction import extract_sequence
from datamodules.keypoints import KeypointParams
from datamodules.patches import PatchParams
from datamodules.scans.sequence import ScanSequence
from datamodules.scans.span import FrameSpan
from datamodules.storage import encode
from datamodules.tracks import TrackParams


def build_sequence(source: Callable[..., ScanSequence], sequence_arg: str, entry) -> ScanSequence:
    """The sequence of a config entry: the source's `sequence_arg` value, or `{id: VALUE, span: [a, b]}`."""
    if isinstance(entry, Mapping):
        seq = source(**{sequence_arg: entry["id"]})
        return FrameSpan(seq, *entry["span"]) if entry.get("span") else seq
    return source(**{sequence_arg: entry})


@dataclass(frozen=True)
class PartJob:
    """Extract the sequence of `entry` into the part `directory`."""

    source: Callable[..., ScanSequence]
    sequence_arg: str
    entry: object
    directory: Path
    keypoints: KeypointParams
    tracks: TrackParams
    patch: PatchParams
    storage: str

    def run(self, progress: bool = True) -> None:
        seq = build_sequence(self.source, self.sequence_arg, self.entry)
        split = self.directory.parent.name
        bar = (functools.partial(tqdm, desc=f"extract {split} {seq.name}", unit="window", leave=False)
               if progress else None)
        ex = extract_sequence(seq, self.keypoints, self.tracks, self.patch, progress=bar)
        save_arrays(self.directory, {**encode(ex.patches, self.storage), "track": ex.track, "frame": ex.frame,
                                     "world": ex.world}, {"name": seq.name, "storage": self.storage, **ex.stats})


def _init_worker(threads: int) -> None:
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


def run_jobs(jobs: list[PartJob], workers: int, threads: int) -> None:
    """Run `jobs` in this process (`workers` 1) or in a pool of `workers` spawned processes, each with
    `threads` numba threads."""
    if workers <= 1 or len(jobs) <= 1:
        previous = numba.get_num_threads()
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        try:
            for job in jobs:
                job.run()
        finally:
            numba.set_num_threads(previous)
        return
    workers = min(workers, len(jobs))
    context = multiprocessing.get_context("spawn")  # no fork of a process holding OpenMP / torch threads
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker, initargs=(threads,)) as pool:
        futures = [pool.submit(job.run, False) for job in jobs]
        for future in tqdm(as_completed(futures), total=len(futures), desc=f"extract ({workers} processes)",
                           unit="sequence"):
            future.result()
