"""`MixDataModule`: several `PatchPairDataModule` parts in one run (`conf/data/mix.yaml`).

Each part keeps its own source, sensor, sequences per split and cache directory, so adding a part
extracts only that part. Training items come from part p with probability weight_p / the sum of the
weights of the parts that have training data (whatever the parts' sizes), uniformly within the part;
validation and test sets are the parts' sets one after another. All parts must cut the same patches
(patch definition, keypoint sampling, channels): that is what a checkpoint records and what
`Descriptor.describe` reproduces. Parts are taken as different places (their place ids never coincide), so
two parts must not hold the same recording: in-batch mining (`zoo.models.mining`) would pair a spot with itself.

    dm = MixDataModule(parts={"sim": sim_dm, "drive": drive_dm}, weights={"sim": 1, "drive": 1})
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import asdict

import lightning as L
import numpy as np
import torch
from torch.utils.data import ConcatDataset, DataLoader, Sampler

from datamodules.datamodule import SPLITS, PatchPairDataModule
from datamodules.datasets import PairPatches
from datamodules.errors import DataError
from datamodules.workers import check_nice, loader


class MixDataModule(L.LightningDataModule):
    """Parts by name, each a `PatchPairDataModule`; see the module docstring."""

    def __init__(self, parts: Mapping[str, PatchPairDataModule], weights: Mapping[str, float] | None = None,
                 batch_size: int = 64, eval_batch_size: int = 256, num_workers: int = 2, worker_nice: int = 10,
                 name: str = "mix", **single_source):
        """`worker_nice`: as `PatchPairDataModule`'s; `single_source`: keys of one source's data config given
        to the mix (as the experiment presets do), refused: they belong to a part."""
        super().__init__()
        if single_source:
            keys = ", ".join(f"data.{k}" for k in sorted(single_source))
            raise DataError(f"data={name} takes no {keys}: settings of one source (the experiment presets set "
                            "them); give them per part (data.parts.<part>.<key>=...) or train on one source")
        if not parts:
            raise DataError("data.parts is empty: give at least one part (see conf/data/mix.yaml)")
        self.parts, self.name = dict(parts), name
        weights = dict(weights or {})
        unknown = sorted(set(weights) - set(self.parts))
        if unknown:
            raise DataError(f"data.weights names no part: {unknown}; parts are {sorted(self.parts)}")
        self.weights = {key: float(weights.get(key, 1.0)) for key in self.parts}
        bad = {key: w for key, w in self.weights.items() if not w >= 0}
        if bad or not any(self.weights.values()):
            raise DataError(f"data.weights={self.weights}: weights must be >= 0, at least one > 0")
        self.batch_size, self.eval_batch_size, self.num_workers = batch_size, eval_batch_size, num_workers
        self.worker_nice = check_nice(worker_nice)
        first, *rest = self.parts.items()
        for key, part in rest:
            for field in ("patch", "keypoints"):
                mine, theirs = asdict(getattr(part, field)), asdict(getattr(first[1], field))
                for name, value in mine.items():
                    if value != theirs[name]:
                        raise DataError(f"data.parts.{key}.{field}.{name}={value}, but data.parts.{first[0]}."
                                        f"{field}.{name}={theirs[name]}: every part must cut the same patches")
            if part.channels != first[1].channels:
                raise DataError(f"data.parts.{key}.channels={list(part.channels)}, but data.parts.{first[0]}."
                                f"channels={list(first[1].channels)}: every part must give the same channels")
            if part.negatives != first[1].negatives:
                raise DataError(f"data.parts.{key}.negatives={part.negatives}, but data.parts.{first[0]}."
                                f"negatives={first[1].negatives}: every part's items must be pairs of one kind")
        self.channels = first[1].channels

    @property
    def in_channels(self) -> int:
        return next(iter(self.parts.values())).in_channels

    def model_data(self, sensor: str) -> dict:
        """What a checkpoint keeps (as `PatchPairDataModule.model_data`), trained-on frames of every part."""
        data = next(iter(self.parts.values())).model_data(sensor)
        data["name"] = self.name
        data["trained_on"] = [r for part in self.parts.values() for r in part.model_data(sensor)["trained_on"]]
        return data

    def prepare_data(self) -> None:
        for part in self._attached():
            part.prepare_data()

    def setup(self, stage: str | None = None) -> None:
        base = (0, 0)
        for part in self._attached():
            part.setup(stage)
            if "train" in part.datasets:  # parts are different places: their place ids never coincide
                store = part.datasets["train"].store
                store.place_base = base
                base = (base[0] + len(store.parts), base[1] + store.track_count)
        self.datasets = {}
        for split in SPLITS:
            named = {key: part.datasets[split] for key, part in self.parts.items() if split in part.datasets}
            if named:
                self.datasets[split] = Parts(list(named.values()))
                if split == "train":
                    self.train_parts = list(named)

    def _attached(self) -> list[PatchPairDataModule]:
        """The parts, seeing this module's trainer (under DDP every rank extracts its share of each part)."""
        for part in self.parts.values():
            part.trainer = getattr(self, "trainer", None)
        return list(self.parts.values())

    def train_dataloader(self) -> DataLoader:
        data = self._dataset("train")
        weights = [self.weights[key] for key in self.train_parts]
        if not any(weights):
            raise DataError(f"data.weights={self.weights}: every part with training data has weight 0")
        return loader(data, self.num_workers, self.worker_nice, batch_size=self.batch_size, drop_last=True,
                      sampler=PartSampler(data.cumulative_sizes, weights))

    def val_dataloader(self) -> DataLoader:
        return loader(self._dataset("val"), self.num_workers, self.worker_nice, batch_size=self.eval_batch_size)

    def test_dataloader(self) -> DataLoader:
        """Every part's test patches, each once (`PairPatches`), as `PatchPairDataModule.test_dataloader`."""
        return loader(PairPatches(self._dataset("test").datasets), self.num_workers, self.worker_nice,
                      persistent=False, batch_size=self.eval_batch_size)

    def _dataset(self, split: str) -> ConcatDataset:
        if split not in self.datasets:
            raise DataError(f"data.parts: no part has {split} data (no sequences or no tracks); give one part "
                            f"{split} sequences")
        return self.datasets[split]


class Parts(ConcatDataset):
    """The parts' datasets one after another; a batch is fetched part by part, with each part's own
    batched fetch (`__getitems__`) where it has one."""

    def __getitems__(self, items: list[int]) -> list:
        index = np.asarray(items, np.int64)
        part = np.searchsorted(self.cumulative_sizes, index, side="right")
        out = [None] * len(index)
        for p in np.unique(part):
            where = np.flatnonzero(part == p)
            local = (index[where] - (self.cumulative_sizes[p - 1] if p else 0)).tolist()
            data = self.datasets[p]
            fetched = data.__getitems__(local) if hasattr(data, "__getitems__") else [data[i] for i in local]
            for k, item in zip(where, fetched):
                out[k] = item
        return out


class PartSampler(Sampler[int]):
    """Indices into parts laid end to end (`ends`: cumulative sizes): each draw picks part p with
    probability weights[p] / sum(weights), then an item of it uniformly; an epoch is as many draws as
    items. Drawing parts, not items, keeps it to one category per part (torch.multinomial takes at most
    2^24)."""

    CHUNK = 1 << 16

    def __init__(self, ends: list[int], weights: list[float]):
        self.ends, self.weights = torch.as_tensor(ends), torch.as_tensor(weights, dtype=torch.float64)
        self.sizes = torch.diff(self.ends, prepend=torch.zeros(1, dtype=self.ends.dtype))

    def __len__(self) -> int:
        return int(self.ends[-1])

    def __iter__(self) -> Iterator[int]:
        for start in range(0, len(self), self.CHUNK):  # drawn in chunks: an epoch of full KITTI is ~1e8 draws
            n = min(self.CHUNK, len(self) - start)
            part = torch.multinomial(self.weights, n, replacement=True)
            offset = (torch.rand(n, dtype=torch.float64) * self.sizes[part]).long()
            yield from (self.ends[part] - self.sizes[part] + offset).tolist()
