"""`MixDataModule`: several `PatchPairDataModule` parts in one run (`conf/data/mix.yaml`).

Each part keeps its own source, sensor, sequences per split and cache directory, so adding a part
extracts only that part. Training items come from part p with probability weight_p / sum of weights
(whatever the parts' sizes); validation and test sets are the parts' sets one after another. All parts
must cut the same patches (patch definition, keypoint sampling, channels): that is what a checkpoint
records and what `Descriptor.describe` reproduces.

    dm = MixDataModule(parts={"sim": sim_dm, "drive": drive_dm}, weights={"sim": 1, "drive": 1})
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict

import lightning as L
import numpy as np
import torch
from torch.utils.data import ConcatDataset, DataLoader, WeightedRandomSampler

from datamodules.datamodule import SPLITS, PatchPairDataModule
from datamodules.errors import DataError


class MixDataModule(L.LightningDataModule):
    """Parts by name, each a `PatchPairDataModule`; see the module docstring."""

    def __init__(self, parts: Mapping[str, PatchPairDataModule], weights: Mapping[str, float] | None = None,
                 batch_size: int = 32, eval_batch_size: int = 256, num_workers: int = 2, name: str = "mix"):
        super().__init__()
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
        self.patch, self.keypoints, self.channels = first[1].patch, first[1].keypoints, first[1].channels

    @property
    def in_channels(self) -> int:
        return len(self.channels)

    @property
    def stats(self) -> dict[str, dict]:
        return {key: part.stats for key, part in self.parts.items()}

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
        for part in self._attached():
            part.setup(stage)
        self.datasets = {}
        for split in SPLITS:
            named = {key: part.datasets[split] for key, part in self.parts.items() if split in part.datasets}
            if named:
                self.datasets[split] = ConcatDataset(list(named.values()))
                if split == "train":
                    self.train_parts = list(named)

    def _attached(self) -> list[PatchPairDataModule]:
        """The parts, seeing this module's trainer (under DDP every rank extracts its share of each part)."""
        for part in self.parts.values():
            part.trainer = getattr(self, "trainer", None)
        return list(self.parts.values())

    def train_dataloader(self) -> DataLoader:
        data = self._dataset("train")
        sizes = np.diff(data.cumulative_sizes, prepend=0)
        item = np.concatenate([np.full(n, self.weights[key] / n) for key, n in zip(self.train_parts, sizes)])
        if not item.any():
            raise DataError(f"data.weights={self.weights}: every part with training data has weight 0")
        sampler = WeightedRandomSampler(torch.from_numpy(item), num_samples=len(data), replacement=True)
        return DataLoader(data, batch_size=self.batch_size, sampler=sampler, num_workers=self.num_workers,
                          persistent_workers=self.num_workers > 0, drop_last=True)

    def val_dataloader(self) -> DataLoader:
        return self._eval_loader("val")

    def test_dataloader(self) -> DataLoader:
        return self._eval_loader("test")

    def _eval_loader(self, split: str) -> DataLoader:
        return DataLoader(self._dataset(split), batch_size=self.eval_batch_size, num_workers=self.num_workers,
                          persistent_workers=self.num_workers > 0)

    def _dataset(self, split: str) -> ConcatDataset:
        if split not in self.datasets:
            raise DataError(f"data.parts: no part has {split} data (no sequences or no tracks); give one part "
                            f"{split} sequences")
        return self.datasets[split]
