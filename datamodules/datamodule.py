"""`PatchPairDataModule`: extraction into the cache in `prepare_data()` (under multi-process DDP in
`setup()`, every rank extracting its share), memory-mapped pair datasets in `setup()`. Usable from Hydra
(`conf/data/*.yaml`) and from plain Python:

    dm = PatchPairDataModule(source=functools.partial(SyntheticSequence, frames=20),
                             sequence_arg="seed", sequences={"train": [0, 1], "val": [2], "test": [3]})
    dm.prepare_data(); dm.setup(); batch = next(iter(dm.train_dataloader()))

Splits are by sequence, never by pair. A sequence entry is the value of the source's `sequence_arg`,
or a mapping `{id: VALUE, span: [a, b]}` that keeps the frames from fraction a to fraction b of the
sequence (so one folder can give train, val and test frames).
"""
from __future__ import annotations

import functools
import json
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path

import lightning as L
import numpy as np
from torch.utils.data import DataLoader, Dataset

from datamodules.augment import AugmentParams
from datamodules.cache import (
    DEFAULT_CACHE,
    clear_temporaries,
    config_hash,
    load_arrays,
    save_arrays,
    write_json,
)
from datamodules.datasets import (
    NEGATIVES,
    FixedPairs,
    PairPatches,
    PatchStore,
    TrainPairs,
)
from datamodules.errors import DataError
from datamodules.extraction import EXTRACTION_VERSION
from datamodules.keypoints import KeypointParams
from datamodules.pairs import (
    PairParams,
    evaluation_pairs,
    negative_pairs,
    positive_pairs,
)
from datamodules.parallel import PartJob, build_sequence, run_jobs
from datamodules.params import config_params
from datamodules.patches import CHANNELS, PatchParams
from datamodules.scans.sequence import ScanSequence
from datamodules.storage import check_storage
from datamodules.tracks import TrackParams
from datamodules.workers import check_nice, loader

SPLITS = ("train", "val", "test")
# Source options added after caches existed: at these values they change nothing, and are left out of
# the cache key and of the trained-on records, so existing caches (a full KITTI) keep their key.
_NEUTRAL = {"deskew": False, "motion_distortion": False}


def _patch_key(patch: PatchParams) -> dict:
    """The patch definition in the cache key; a single scale leaves `scales` out, so caches written
    before patches had scales stay valid."""
    key = asdict(patch)
    if patch.scales == (1.0,):
        del key["scales"]
    return key


class PatchPairDataModule(L.LightningDataModule):
    """Patch pairs from any scan source; see the module docstring."""

    def __init__(self, source: Callable[..., ScanSequence], sequences: Mapping[str, list],
                 sequence_arg: str = "sequence", keypoints: dict | None = None, tracks: dict | None = None,
                 patch: dict | None = None, pairs: dict | None = None,
                 channels: tuple[str, ...] | list[str] = CHANNELS, cache_dir: str | Path | None = None,
                 batch_size: int = 64, eval_batch_size: int = 256, num_workers: int = 2, name: str = "data",
                 extract_workers: int | None = None, storage: str = "sparse", augment: dict | None = None,
                 negatives: str = "in_batch", worker_nice: int = 10, **info):
        """`extract_workers`: processes extracting sequences at once (None: the cores, shared by the DDP
        processes of a node); `storage`: how the cache stores patches (`datamodules.storage`);
        `augment`: training-time augmentation (`datamodules.augment`, not part of the cache);
        `negatives`: where the training batches' negative pairs come from, `in_batch` or `sampled`
        (`TrainPairs`; not part of the cache either); `worker_nice`: how much lower the loader workers'
        scheduling priority is than training's (`datamodules.workers`; 0: the same);
        `info`: descriptive keys of the data config (root, poses, layout), kept for reports."""
        super().__init__()
        self.source, self.sequence_arg, self.name, self.info = source, sequence_arg, name, info
        self.sequences = {split: list(sequences.get(split) or []) for split in SPLITS}
        self.keypoints = config_params(KeypointParams, keypoints or {}, "data.keypoints")
        self.tracks = config_params(TrackParams, tracks or {}, "data.tracks")
        self.patch = config_params(PatchParams, patch or {}, "data.patch")
        self.pairs = config_params(PairParams, pairs or {}, "data.pairs")
        self.augment = config_params(AugmentParams, augment or {}, "data.augment")
        if negatives not in NEGATIVES:
            raise DataError(f"data.negatives={negatives}: choose one of {list(NEGATIVES)}")
        self.negatives = negatives
        self.channels = tuple(channels)
        if not self.channels or any(c not in CHANNELS for c in self.channels):
            raise DataError(f"data.channels={list(self.channels)}: choose one or both of {list(CHANNELS)}")
        self.batch_size, self.eval_batch_size, self.num_workers = batch_size, eval_batch_size, num_workers
        self.worker_nice = check_nice(worker_nice)
        if extract_workers is not None and (not isinstance(extract_workers, int) or extract_workers < 1):
            raise DataError(f"data.extract_workers={extract_workers}: must be >= 1 (or null for the number of cores)")
        check_storage(storage, self.patch.resolution)
        self.extract_workers, self.storage = extract_workers, storage
        self.cache_root = Path(cache_dir or DEFAULT_CACHE) / "patches"
        self.stats: dict = {}

    @property
    def in_channels(self) -> int:
        return len(self.channels) * len(self.patch.scales)

    def build(self, split: str) -> list[ScanSequence]:
        """The scan sequences of `split`."""
        return [build_sequence(self.source, self.sequence_arg, entry) for entry in self.sequences[split]]

    def _description(self) -> dict:
        source = self.source
        target = source.func if isinstance(source, functools.partial) else source
        kwargs = source.keywords if isinstance(source, functools.partial) else {}
        kwargs = {k: v for k, v in kwargs.items() if k != "cache_dir" and _NEUTRAL.get(k, ...) != v}
        return {"extraction": EXTRACTION_VERSION, "source": f"{target.__module__}.{target.__qualname__}",
                "source_kwargs": kwargs,
                "sequence_arg": self.sequence_arg, "sequences": self.sequences,
                "keypoints": asdict(self.keypoints), "tracks": asdict(self.tracks),
                "patch": _patch_key(self.patch), "pairs": asdict(self.pairs), "storage": self.storage}

    @property
    def cache_dir(self) -> Path:
        """This config's cache directory."""
        return self.cache_root / config_hash(self._description())

    def sequence_records(self, split: str) -> list[dict]:
        """What identifies the frames of `split`: source, its settings, sequence id (folders resolved) and
        span — recorded in checkpoints, so `zoo.eval` can tell frames a model was trained on."""
        description = self._description()
        records = []
        for entry in self.sequences[split]:
            ident, span = (entry["id"], entry.get("span")) if isinstance(entry, Mapping) else (entry, None)
            if isinstance(ident, str) and Path(ident).exists():
                ident = str(Path(ident).resolve())
            records.append({"source": description["source"], "source_kwargs": description["source_kwargs"],
                            "id": ident, "span": list(span) if span else [0.0, 1.0]})
        return json.loads(json.dumps(records, default=lambda o: asdict(o) if is_dataclass(o) else str(o)))

    def model_data(self, sensor: str) -> dict:
        """The data description a checkpoint keeps: patch definition, keypoint sampling, channels, sensor
        and the train/val frames."""
        return {"name": self.name, "sensor": sensor, "patch": asdict(self.patch), "keypoints": asdict(self.keypoints),
                "channels": list(self.channels), "extraction_version": EXTRACTION_VERSION,
                "trained_on": self.sequence_records("train") + self.sequence_records("val")}

    # ---- extraction -------------------------------------------------------------------------
    def prepare_data(self) -> None:
        """Extract every split into the cache, unless a valid cache exists; resumes finished parts.
        Under multi-process DDP, `setup` extracts instead, each rank its share."""
        if self._distributed():
            return
        if self._load_meta():
            return
        self._begin()
        start = time.perf_counter()
        run_jobs(self._jobs(), *self._processes())
        self._finish(time.perf_counter() - start)

    def _distributed(self) -> bool:
        trainer = getattr(self, "trainer", None)
        return trainer is not None and trainer.world_size > 1

    def _processes(self) -> tuple[int, int]:
        """(extraction processes, threads each) sharing this process's cores with the node's other ranks."""
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        cores = max(1, cores // (self.trainer.num_devices if self._distributed() else 1))
        workers = self.extract_workers or cores
        return workers, max(1, cores // workers)

    def _jobs(self, rank: int = 0, world: int = 1) -> list[PartJob]:
        """The missing parts among every `world`-th part from `rank` (all parts: the same shares on every
        rank, whatever others have finished)."""
        parts = [(split, i, entry) for split in SPLITS for i, entry in enumerate(self.sequences[split])]
        jobs = [PartJob(self.source, self.sequence_arg, entry, self.cache_dir / split / f"{i:03d}", self.keypoints,
                        self.tracks.split(split), self.patch, self.storage)
                for split, i, entry in parts[rank::world]]
        return [job for job in jobs if load_arrays(job.directory) is None]

    def _begin(self) -> None:
        root = self.cache_dir
        root.mkdir(parents=True, exist_ok=True)
        clear_temporaries(root)

    def _extract_distributed(self) -> None:
        """Each DDP rank extracts its share of the missing parts into the shared cache; rank 0 then writes
        the pairs and `meta.json`, once, after a barrier. Rank 0 decides whether the cache is complete, so
        every rank takes the same path; a rank that fails stops all of them."""
        trainer = self.trainer
        strategy, rank, world = trainer.strategy, trainer.global_rank, trainer.world_size
        if strategy.broadcast(self._valid_meta(self.cache_dir) is not None if rank == 0 else None, src=0):
            self._load_meta()
            return
        if rank == 0:
            self._begin()
        strategy.barrier()
        start = time.perf_counter()
        jobs = self._jobs(rank, world)
        names = ", ".join(str(job.directory.relative_to(self.cache_dir)) for job in jobs) or "none missing"
        print(f"rank {rank} of {world}: extracting {len(jobs)} parts of {self.cache_dir.name}: {names}", flush=True)
        error = None
        try:
            run_jobs(jobs, *self._processes())
        except Exception as e:  # noqa: BLE001 - re-raised below, after telling the other ranks
            error = e
        if not strategy.reduce_boolean_decision(error is None, all=True):
            if error is not None:
                raise error
            raise DataError(f"{self.cache_dir}: another rank failed to extract its parts (see its error)")
        if rank == 0:
            self._finish(time.perf_counter() - start)
        strategy.barrier()
        if not self._load_meta():
            raise DataError(f"{self.cache_dir}: meta.json missing after extraction; is the cache directory shared by "
                            "every node (data.cache_dir)?")

    def _load_meta(self) -> bool:
        meta = self._valid_meta(self.cache_dir)
        if meta is not None:
            self.stats = meta["stats"]
        return meta is not None

    def _finish(self, seconds: float) -> None:
        """Pairs of every split from the finished parts, then `meta.json` (last: it marks a complete cache)."""
        root = self.cache_dir
        stats = {split: self._prepare_split(root, split) for split in SPLITS}
        stats["extraction_seconds"] = seconds
        write_json(root / "meta.json", {"description": self._description(), "stats": stats})
        self.stats = stats

    def _prepare_split(self, root: Path, split: str) -> dict:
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
                                       self.pairs.negative_min_distance, rng)
            arrays = {"positives": positives, "negatives": negatives}
            stats |= {"negatives": len(negatives), "pairs": len(negatives)}
        else:
            count = self.pairs.test_pairs if split == "test" else self.pairs.val_pairs
            pairs, labels = evaluation_pairs(positives, track, world, group, count,
                                             self.pairs.negative_min_distance, rng)
            arrays = {"pairs": pairs, "labels": labels, "positives": positives}
            stats["pairs"] = len(pairs)
        save_arrays(root / split / "pairs", arrays, {})
        stats["positives"] = len(positives)
        return stats

    def _valid_meta(self, root: Path) -> dict | None:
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

    # ---- datasets ---------------------------------------------------------------------------
    def store(self, split: str, channels: tuple[str, ...] | None = None) -> PatchStore:
        """The patches of `split` (after `prepare_data`), with `channels` (default: the config's)."""
        n = self.stats.get(split, {}).get("sequences", 0)
        dirs = [self.cache_dir / split / f"{i:03d}" for i in range(n)]
        sizes = [load_arrays(d)[1]["shapes"]["track"][0] for d in dirs]
        return PatchStore(dirs, sizes, tuple(channels or self.channels), self.patch)

    def pair_arrays(self, split: str) -> dict[str, np.ndarray]:
        loaded = load_arrays(self.cache_dir / split / "pairs")
        if loaded is None:
            raise DataError(f"data.sequences.{split} is empty or gave no tracks: nothing to load for {split}")
        return loaded[0]

    def setup(self, stage: str | None = None) -> None:
        if not self.stats and self._distributed():
            self._extract_distributed()
        elif not self.stats:
            self.prepare_data()
        self.datasets = {}
        for split in SPLITS:
            if self.stats.get(split, {}).get("tracks", 0) == 0:
                continue
            store, arrays = self.store(split), self.pair_arrays(split)
            self.datasets[split] = (TrainPairs(store, arrays["positives"], arrays["negatives"], self.augment,
                                               self.negatives)
                                    if split == "train"
                                    else FixedPairs(store, arrays["pairs"], arrays["labels"]))

    def _dataset(self, split: str) -> Dataset:
        if split not in self.datasets:
            raise DataError(f"data.sequences.{split}: no {split} data in this config (no sequences or no "
                            "tracks); give it sequences")
        return self.datasets[split]

    def _loader(self, split: str, shuffle: bool) -> DataLoader:
        return loader(self._dataset(split), self.num_workers, self.worker_nice, shuffle=shuffle, drop_last=shuffle,
                      batch_size=self.batch_size if shuffle else self.eval_batch_size)

    def train_dataloader(self) -> DataLoader:
        items = len(self._dataset("train"))
        if items < self.batch_size:  # drop_last: no batch at all
            raise DataError(f"data.sequences.train gives {items} training items ({self.negatives} negatives), fewer "
                            f"than data.batch_size={self.batch_size}: give more sequences or a smaller batch")
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        """The test pairs' patches, each once (`PairPatches`): the model scores the pairs after describing them."""
        return loader(PairPatches([self._dataset("test")]), self.num_workers, self.worker_nice, persistent=False,
                      batch_size=self.eval_batch_size)


def _concat(parts: list[dict[str, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split-wide track ids (made unique across sequences), world points and sequence index."""
    offsets = np.cumsum([0] + [int(p["track"].max()) + 1 if len(p["track"]) else 0 for p in parts])
    track = np.concatenate([np.asarray(p["track"]) + o for p, o in zip(parts, offsets)])
    world = np.concatenate([np.asarray(p["world"], np.float64) for p in parts])
    group = np.concatenate([np.full(len(p["track"]), i) for i, p in enumerate(parts)])
    return track, world, group
