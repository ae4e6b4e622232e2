"""`PatchCache`: the extracted patches and pairs of one data config, in the cache directory named by a hash
of what they depend on. It extracts the missing parts (in this process's worker pool, or each DDP rank its
share), writes the pairs and `meta.json` last (a complete cache), validates a cache before using it and
rebuilds what is missing or damaged, and opens the splits' patch stores and pair arrays.
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lightning.pytorch.strategies import Strategy

from datamodules.cache import clear_temporaries, config_hash, load_arrays, save_arrays, write_json
from datamodules.datasets import PatchStore
from datamodules.errors import DataError
from datamodules.keypoints import KeypointParams
from datamodules.pairs import PairParams, evaluation_pairs, negative_pairs, positive_pairs
from datamodules.parallel import PartJob, run_jobs
from datamodules.patches import PatchParams
from datamodules.scans.sequence import ScanSequence
from datamodules.tracks import TrackParams

SPLITS = ("train", "val", "test")


@dataclass
class PatchCache:
    """The cache of `description` (what the patches and pairs depend on) below `root`; the other fields say
    how to extract it. `stats` are those of `meta.json` once the cache is complete."""

    root: Path
    description: dict
    source: Callable[..., ScanSequence]
    sequence_arg: str
    sequences: dict[str, list]
    keypoints: KeypointParams
    tracks: TrackParams
    patch: PatchParams
    pairs: PairParams
    storage: str
    extract_workers: int | None = None

    def __post_init__(self) -> None:
        self.stats: dict = {}

    @property
    def directory(self) -> Path:
        return self.root / config_hash(self.description)

    def load(self) -> bool:
        """Whether the cache is complete and valid; then its `stats` are read."""
        meta = self._valid_meta()
        if meta is not None:
            self.stats = meta["stats"]
        return meta is not None

    def extract(self, ranks_per_node: int = 1) -> None:
        """Extract the missing parts, then the pairs; a valid cache is left as it is."""
        if self.load():
            return
        self._begin()
        start = time.perf_counter()
        run_jobs(self._jobs(), *self._processes(ranks_per_node))
        self._finish(time.perf_counter() - start)

    def extract_distributed(self, strategy: Strategy, rank: int, world: int, ranks_per_node: int) -> None:
        """Each DDP rank extracts its share of the missing parts into the shared cache; rank 0 then writes
        the pairs and `meta.json`, once, after a barrier. Rank 0 decides whether the cache is complete, so
        every rank takes the same path; a rank that fails stops all of them."""
        if strategy.broadcast(self._valid_meta() is not None if rank == 0 else None, src=0):
            self.load()
            return
        if rank == 0:
            self._begin()
        strategy.barrier()
        start = time.perf_counter()
        jobs = self._jobs(rank, world)
        names = ", ".join(str(job.directory.relative_to(self.directory)) for job in jobs) or "none missing"
        print(f"rank {rank} of {world}: extracting {len(jobs)} parts of {self.directory.name}: {names}", flush=True)
        error = None
        try:
            run_jobs(jobs, *self._processes(ranks_per_node))
        except Exception as e:  # noqa: BLE001 - re-raised below, after telling the other ranks
            error = e
        if not strategy.reduce_boolean_decision(error is None, all=True):
            if error is not None:
                raise error
            raise DataError(f"{self.directory}: another rank failed to extract its parts (see its error)")
        if rank == 0:
            self._finish(time.perf_counter() - start)
        strategy.barrier()
        if not self.load():
            raise DataError(f"{self.directory}: meta.json missing after extraction; is the cache directory shared "
                            "by every node (data.cache_dir)?")

    def store(self, split: str, channels: tuple[str, ...]) -> PatchStore:
        """The patches of `split` (of a complete cache) with `channels`."""
        n = self.stats.get(split, {}).get("sequences", 0)
        dirs = [self.directory / split / f"{i:03d}" for i in range(n)]
        sizes = [load_arrays(d)[1]["shapes"]["track"][0] for d in dirs]
        return PatchStore(dirs, sizes, tuple(channels), self.patch)

    def pair_arrays(self, split: str) -> dict[str, np.ndarray]:
        """The pairs of `split`: positives and negatives (train), or pairs, labels and positives."""
        loaded = load_arrays(self.directory / split / "pairs")
        if loaded is None:
            raise DataError(f"data.sequences.{split} is empty or gave no tracks: nothing to load for {split}")
        return loaded[0]

    def _processes(self, ranks_per_node: int) -> tuple[int, int]:
        """(extraction processes, threads each) sharing this process's cores with the node's other ranks."""
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        cores = max(1, cores // ranks_per_node)
        workers = self.extract_workers or cores
        return workers, max(1, cores // workers)

    def _jobs(self, rank: int = 0, world: int = 1) -> list[PartJob]:
        """The missing parts among every `world`-th part from `rank` (all parts: the same shares on every
        rank, whatever others have finished)."""
        parts = [(split, i, entry) for split in SPLITS for i, entry in enumerate(self.sequences[split])]
        jobs = [PartJob(self.source, self.sequence_arg, entry, self.directory / split / f"{i:03d}", self.keypoints,
                        self.tracks.split(split), self.patch, self.storage)
                for split, i, entry in parts[rank::world]]
        return [job for job in jobs if load_arrays(job.directory) is None]

    def _begin(self) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        clear_temporaries(self.directory)

    def _finish(self, seconds: float) -> None:
        """Pairs of every split from the finished parts, then `meta.json` (last: it marks a complete cache)."""
        stats = {split: self._prepare_split(split) for split in SPLITS}
        stats["extraction_seconds"] = seconds
        write_json(self.directory / "meta.json", {"description": self.description, "stats": stats})
        self.stats = stats

    def _prepare_split(self, split: str) -> dict:
        root = self.directory
        parts, stats = [], {"sequences": 0, "keypoints": 0, "tracks": 0, "patches": 0}
        for i in range(len(self.sequences[split])):
            loaded = load_arrays(root / split / f"{i:03d}")
            if loaded is None:
                raise DataError(f"{root / split / f'{i:03d}'}: part missing after extraction; run again to extract it")
            arrays, info = loaded
            parts.append(arrays)
            stats["sequences"] += 1
            for key in ("keypoints", "tracks"):
                stats[key] += info[key]
            stats["patches"] += len(arrays["track"])
            if "exact_agreement" in info:
                stats.setdefault("exact_agreement", []).append(info["exact_agreement"])
        if "exact_agreement" in stats:
            stats["exact_agreement"] = float(np.mean(stats["exact_agreement"]))
        if not parts:
            return stats
        track, world, group = _concat(parts)
        rng = np.random.default_rng([self.pairs.seed, SPLITS.index(split)])
        positives = positive_pairs(track)
        swap = rng.random(len(positives)) < 0.5  # either frame first: no earlier -> later cue for the head
        positives[swap] = positives[swap, ::-1]
        if split == "train":
            negatives = negative_pairs(track, world, group, len(positives) * self.pairs.neg_per_pos,
                                       self.pairs.negative_min_distance, rng, self.pairs.negative_max_distance)
            arrays = {"positives": positives, "negatives": negatives}
            stats |= {"negatives": len(negatives), "pairs": len(negatives)}
        else:
            count = self.pairs.test_pairs if split == "test" else self.pairs.val_pairs
            pairs, labels = evaluation_pairs(positives, track, world, group, count,
                                             self.pairs.negative_min_distance, rng, self.pairs.negative_max_distance)
            arrays = {"pairs": pairs, "labels": labels, "positives": positives}
            stats["pairs"] = len(pairs)
        save_arrays(root / split / "pairs", arrays, {})
        stats["positives"] = len(positives)
        return stats

    def _valid_meta(self) -> dict | None:
        root = self.directory
        try:
            meta = json.loads((root / "meta.json").read_text())
        except (OSError, json.JSONDecodeError):
            return None
        for split in SPLITS:
            n = meta["stats"][split]["sequences"]
            names = [f"{i:03d}" for i in range(n)] + (["pairs"] if n else [])
            if any(load_arrays(root / split / name) is None for name in names):
                print(f"cache {root}: {split} data missing or damaged; rebuilding what is needed")
                (root / "meta.json").unlink()
                return None
        return meta


def _concat(parts: list[dict[str, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split-wide track ids (made unique across sequences), world points and sequence index."""
    offsets = np.cumsum([0] + [int(p["track"].max()) + 1 if len(p["track"]) else 0 for p in parts])
    track = np.concatenate([np.asarray(p["track"]) + o for p, o in zip(parts, offsets)])
    world = np.concatenate([np.asarray(p["world"], np.float64) for p in parts])
    group = np.concatenate([np.full(len(p["track"]), i) for i, p in enumerate(parts)])
    return track, world, group
