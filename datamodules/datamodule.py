"""`PatchPairDataModule`: extraction into the cache (`datamodules.patch_cache`) in `prepare_data()` (under
multi-process DDP in `setup()`, every rank extracting its share), memory-mapped pair datasets in `setup()`. Usable from Hydra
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
from collections.abc import Callable, Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path

import lightning as L
import numpy as np
from torch.utils.data import DataLoader, Dataset

from datamodules.augment import AugmentParams
from datamodules.batching import PlaceBatches
from datamodules.cache import DEFAULT_CACHE
from datamodules.datasets import NEGATIVES, FixedPairs, PairPatches, PatchStore, TrainPairs
from datamodules.errors import DataError
from datamodules.extraction import EXTRACTION_VERSION
from datamodules.keypoints import KeypointParams
from datamodules.pairs import PairParams
from datamodules.parallel import build_sequence
from datamodules.params import config_params
from datamodules.patch_cache import SPLITS, PatchCache
from datamodules.patches import CHANNELS, PatchParams
from datamodules.scans.sequence import ScanSequence
from datamodules.storage import check_storage
from datamodules.tracks import TrackParams
from datamodules.workers import check_nice, loader

# Source options that change nothing at these values: left out of the cache key and of the trained-on
# records, so a cache extracted without them (a full KITTI) keeps its key.
_NEUTRAL = {"deskew": False, "motion_distortion": False}


def _key(params, defaults: dict) -> dict:
    """`params` (a dataclass) for the cache key, leaving out the fields at the given values: fields added
    later keep the caches written before them valid while they keep their defaults."""
    return {k: v for k, v in asdict(params).items() if k not in defaults or defaults[k] != v}


class PatchPairDataModule(L.LightningDataModule):
    """Patch pairs from any scan source; see the module docstring."""

    def __init__(self, source: Callable[..., ScanSequence], sequences: Mapping[str, list],
                 sequence_arg: str = "sequence", keypoints: dict | None = None, tracks: dict | None = None,
                 patch: dict | None = None, pairs: dict | None = None,
                 channels: tuple[str, ...] | list[str] = CHANNELS, cache_dir: str | Path | None = None,
                 batch_size: int = 64, eval_batch_size: int = 256, num_workers: int = 2, name: str = "data",
                 extract_workers: int | None = None, storage: str = "sparse", augment: dict | None = None,
                 negatives: str = "in_batch", worker_nice: int = 10, neighbours: int = 0,
                 neighbour_radius: float = 4.0, **info):
        """`extract_workers`: processes extracting sequences at once (None: the cores, shared by the DDP
        processes of a node); `storage`: how the cache stores patches (`datamodules.storage`);
        `augment`: training-time augmentation (`datamodules.augment`, not part of the cache);
        `negatives`: where the training batches' negative pairs come from, `in_batch` or `sampled`
        (`TrainPairs`; not part of the cache either); `neighbours`, `neighbour_radius`: in-batch batches
        drawn around places (`datamodules.batching.PlaceBatches`; 0: random batches); `worker_nice`: how
        much lower the loader workers' scheduling priority is than training's (`datamodules.workers`; 0: the same);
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
        if neighbours and negatives != "in_batch":
            raise DataError(f"data.neighbours={neighbours} draws batches of positive pairs around places for in-batch "
                            f"negatives; with data.negatives={negatives} set data.neighbours=0")
        self.neighbours, self.neighbour_radius = neighbours, neighbour_radius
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
        self.cache = PatchCache(self.cache_root, self._description(), source, sequence_arg, self.sequences,
                                self.keypoints, self.tracks, self.patch, self.pairs, storage, extract_workers)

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
                "keypoints": _key(self.keypoints, {"min_height": 0.0}),
                "tracks": _key(self.tracks, {"min_baseline": (0.0,)}), "patch": _key(self.patch, {"scales": (1.0,)}),
                "pairs": _key(self.pairs, {"negative_max_distance": None}), "storage": self.storage}

    @property
    def cache_dir(self) -> Path:
        """This config's cache directory."""
        return self.cache.directory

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

    def prepare_data(self) -> None:
        """Extract every split into the cache, unless a valid cache exists; resumes finished parts.
        Under multi-process DDP, `setup` extracts instead, each rank its share."""
        if not self._distributed():
            self.cache.extract()

    def _distributed(self) -> bool:
        trainer = getattr(self, "trainer", None)
        return trainer is not None and trainer.world_size > 1

    # ---- datasets ---------------------------------------------------------------------------
    @property
    def stats(self) -> dict:
        """What extraction gave, per split (`meta.json`'s stats; empty before `prepare_data`)."""
        return self.cache.stats

    def store(self, split: str, channels: tuple[str, ...] | None = None) -> PatchStore:
        """The patches of `split` (after `prepare_data`), with `channels` (default: the config's)."""
        return self.cache.store(split, tuple(channels or self.channels))

    def pair_arrays(self, split: str) -> dict[str, np.ndarray]:
        return self.cache.pair_arrays(split)

    def setup(self, stage: str | None = None) -> None:
        if not self.stats and self._distributed():
            trainer = self.trainer
            self.cache.extract_distributed(trainer.strategy, trainer.global_rank, trainer.world_size,
                                           trainer.num_devices)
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
        if not self.neighbours:
            return self._loader("train", shuffle=True)
        if self._distributed():
            raise DataError(f"data.neighbours={self.neighbours}: place batches are drawn in one process; train "
                            "with one device (trainer=cpu or trainer=gpu) or set data.neighbours=0")
        dataset = self._dataset("train")
        places = dataset.store.places(dataset.positives[:, 0])
        batches = PlaceBatches(places[:, 2:] / 1000.0, places[:, 0], places[:, 1], self.batch_size, self.neighbours,
                               self.neighbour_radius, self.pairs.negative_min_distance, self.pairs.seed)
        return loader(dataset, self.num_workers, self.worker_nice, batch_sampler=batches)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        """The test pairs' patches, each once (`PairPatches`): the model scores the pairs after describing them."""
        return loader(PairPatches([self._dataset("test")]), self.num_workers, self.worker_nice, persistent=False,
                      batch_size=self.eval_batch_size)
