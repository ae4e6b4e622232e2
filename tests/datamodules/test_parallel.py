"""Extraction across processes and the sparse patch storage: identical caches, nothing half-written served."""
import functools
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from datamodules.cache import load_arrays
from datamodules.datamodule import PatchPairDataModule
from datamodules.scans.synthetic.sequence import SyntheticSequence
from datamodules.storage import PartPatches, encode
from tests.conftest import REPO

SEQUENCES = {"train": [0, 1], "val": [2], "test": [3]}


def data(cache_dir, **kwargs) -> PatchPairDataModule:
    return PatchPairDataModule(source=functools.partial(SyntheticSequence, frames=5), sequence_arg="seed",
                               sequences=SEQUENCES, cache_dir=cache_dir, keypoints={"radius": 1.5},
                               pairs={"test_pairs": 200, "val_pairs": 100}, num_workers=0, **kwargs)


def cache_files(dm: PatchPairDataModule) -> dict[str, bytes]:
    """Every array of the cache by relative path (the metadata apart: it records timings)."""
    return {str(p.relative_to(dm.cache_dir)): p.read_bytes() for p in sorted(dm.cache_dir.rglob("*.npy"))}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    dm = data(tmp_path_factory.mktemp("serial"), extract_workers=1)
    dm.prepare_data()
    return dm


def test_parallel_extraction_writes_byte_identical_arrays(serial, tmp_path):
    parallel = data(tmp_path, extract_workers=2)
    parallel.prepare_data()
    assert parallel.cache_dir.name == serial.cache_dir.name
    mine, theirs = cache_files(parallel), cache_files(serial)
    assert len(mine) > 4 * 3 and mine.keys() == theirs.keys()
    assert all(mine[k] == theirs[k] for k in mine)


def test_sparse_storage_reads_back_the_dense_patches(serial, tmp_path):
    dense = data(tmp_path, extract_workers=1, storage="dense")
    dense.prepare_data()
    a, b = serial.store("train"), dense.store("train")
    index = np.random.default_rng(0).permutation(len(a))[:300]
    np.testing.assert_array_equal(a.codes(index), b.codes(index))
    sizes = [sum(p.stat().st_size for p in (d.cache_dir / "train").rglob("*.npy")) for d in (serial, dense)]
    assert sizes[0] < sizes[1] / 3  # patches are mostly empty


def test_sparse_encoding_of_known_patches(tmp_path):
    patches = np.zeros((3, 2, 4, 4), np.uint8)
    patches[0, :, 1, 2] = (7, 9)
    patches[2, 0, 3, 3] = 5  # depth only: still an occupied voxel
    patches[2, :, 0, 0] = (1, 255)
    arrays = encode(patches, "sparse")
    np.testing.assert_array_equal(arrays["voxel_start"], [0, 1, 1, 3])
    np.testing.assert_array_equal(arrays["voxel_index"], [6, 0, 15])
    for name, array in arrays.items():
        np.save(tmp_path / f"{name}.npy", array)
    np.testing.assert_array_equal(PartPatches(tmp_path, 4).rows(np.array([2, 0, 1])), patches[[2, 0, 1]])
    none = encode(np.zeros((0, 2, 4, 4), np.uint8), "sparse", chunk=2)  # a sequence without tracks
    assert none["voxel_start"].tolist() == [0] and none["voxel_codes"].shape == (0, 2)
    chunked = encode(patches, "sparse", chunk=2)  # chunks give the same arrays
    assert all(np.array_equal(chunked[k], arrays[k]) for k in arrays)
    scales = np.concatenate([patches, np.zeros_like(patches)], 1)  # two scales: 4 codes per voxel
    scales[1, 2:, 3, 0] = (3, 4)  # a voxel occupied at the larger scale only
    arrays = encode(scales, "sparse")
    assert arrays["voxel_start"].tolist() == [0, 1, 2, 4] and arrays["voxel_codes"].shape == (4, 4)
    for name, array in arrays.items():
        np.save(tmp_path / f"{name}.npy", array)
    np.testing.assert_array_equal(PartPatches(tmp_path, 4).rows(np.array([1, 2, 0])), scales[[1, 2, 0]])


KILLED = """
import functools, sys
from datamodules.datamodule import PatchPairDataModule
from datamodules.scans.synthetic.sequence import SyntheticSequence
PatchPairDataModule(source=functools.partial(SyntheticSequence, frames=5), sequence_arg="seed",
                    sequences={sequences!r}, cache_dir=sys.argv[1], keypoints={{"radius": 1.5}},
                    pairs={{"test_pairs": 200, "val_pairs": 100}}, extract_workers=1).prepare_data()
"""


@pytest.mark.slow
def test_a_process_killed_mid_extraction_leaves_no_part_that_is_served(serial, tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", KILLED.format(sequences=SEQUENCES), str(tmp_path)], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    first = tmp_path / "patches" / serial.cache_dir.name / "train" / "000" / "part.json"
    deadline = time.time() + 240
    while not first.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # while the next part is being extracted or written
    proc.wait()
    root = tmp_path / "patches" / serial.cache_dir.name
    assert first.exists() and not (root / "meta.json").exists()
    finished = [d for d in root.glob("*/[0-9][0-9][0-9]") if load_arrays(d) is not None]
    for d in finished:  # whatever is there under a part's name is complete
        theirs = serial.cache_dir / d.relative_to(root)
        assert all(p.read_bytes() == (theirs / p.name).read_bytes() for p in d.glob("*.npy"))
    again = data(tmp_path, extract_workers=1)
    again.prepare_data()  # resumes: finished parts kept, the rest extracted
    assert cache_files(again) == cache_files(serial)
    assert not list(root.rglob(".*.tmp-*"))
