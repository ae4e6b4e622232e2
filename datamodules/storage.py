"""How a cache part stores its patches: `dense` (one (P, C, R, R) uint8 array, C = 2 per patch scale)
or `sparse` (only the occupied voxels: a patch is mostly empty, code 0 in every channel, so storing each
occupied voxel's position and C codes takes ~5x less disk at the default settings; `zoo.bench` suite
`cache`). Both are memory-mapped and read by row, so a training process never loads a split whole.

Sparse arrays of a part: `voxel_start` (P+1,) int64 row offsets, `voxel_index` (V,) uint16 positions in
the R x R grid, `voxel_codes` (V, C) uint8 codes (depth and intensity of each scale; 0 where a voxel is
empty at that scale).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datamodules.errors import DataError

STORAGES = ("sparse", "dense")


def check_storage(storage: str, resolution: int) -> None:
    if storage not in STORAGES:
        raise DataError(f"data.storage={storage!r}: choose from {', '.join(STORAGES)}")
    if storage == "sparse" and resolution > 256:
        raise DataError(f"data.patch.resolution={resolution}: at most 256 with data.storage=sparse (uint16 voxel "
                        "positions); use data.storage=dense")


def encode(patches: np.ndarray, storage: str, chunk: int = 4096) -> dict[str, np.ndarray]:
    """The arrays that store uint8 patches (P, C, R, R) in `storage` (sparse: `chunk` patches at a time,
    so the temporary index arrays stay small)."""
    if storage == "dense":
        return {"patches": patches}
    p, c, r, _ = patches.shape
    counts, index, codes = [], [], []
    for i in range(0, p, chunk):
        flat = patches[i:i + chunk].reshape(-1, c, r * r)
        row, voxel = np.nonzero((flat != 0).any(axis=1))
        counts.append(np.bincount(row, minlength=len(flat)))
        index.append(voxel.astype(np.uint16))
        codes.append(flat[row, :, voxel])
    start = np.zeros(p + 1, np.int64)
    np.cumsum(np.concatenate(counts) if counts else np.zeros(0, np.int64), out=start[1:])
    return {"voxel_start": start, "voxel_index": np.concatenate(index) if index else np.zeros(0, np.uint16),
            "voxel_codes": np.concatenate(codes) if codes else np.zeros((0, c), np.uint8)}


class PartPatches:
    """Row access to the patches of one memory-mapped part, dense or sparse."""

    def __init__(self, directory: Path, resolution: int):
        self.resolution = resolution
        if (directory / "patches.npy").is_file():
            self.dense = np.load(directory / "patches.npy", mmap_mode="r", allow_pickle=False)
        else:
            self.dense = None
            self.start, self.index, self.codes = (np.load(directory / f"{name}.npy", mmap_mode="r", allow_pickle=False)
                                                  for name in ("voxel_start", "voxel_index", "voxel_codes"))

    @property
    def code_channels(self) -> int:
        """Codes per voxel (2 per patch scale)."""
        return (self.dense if self.dense is not None else self.codes).shape[1]

    def rows(self, rows: np.ndarray) -> np.ndarray:
        """uint8 patches (len(rows), C, R, R)."""
        if self.dense is not None:
            return np.asarray(self.dense[rows])
        r, c = self.resolution, self.code_channels
        begin, end = self.start[rows], self.start[rows + 1]
        counts = end - begin
        owner = np.repeat(np.arange(len(rows)), counts)
        voxel = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(begin, counts)
        out = np.zeros((len(rows), r * r, c), np.uint8)
        out[owner, self.index[voxel]] = self.codes[voxel]
        return out.transpose(0, 2, 1).reshape(len(rows), c, r, r)
