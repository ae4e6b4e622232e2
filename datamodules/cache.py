"""The extraction cache: one directory per data config, named by a hash of everything that determines
its content, holding memory-mapped arrays and a `meta.json`.

Layout: `<root>/<hash>/<split>/<part>/{patches,track,frame,world}.npy + part.json` (one part per
sequence) and `<root>/<hash>/<split>/<pair arrays>.npy`, then `meta.json`, written last. Every part and
the final `meta.json` are written under a temporary name and renamed, so an interrupted extraction
leaves complete parts (reused when it runs again) and no `meta.json` (so it is never mistaken for a
finished cache). On load every array is opened and its shape checked against the metadata; a missing,
truncated or mismatching file makes the cache invalid, and it is rebuilt. Arrays are loaded with
`allow_pickle=False`.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np

VERSION = 2
DEFAULT_CACHE = Path.home() / ".cache" / "lidar_zoo"  # where no cache_dir is given


def config_hash(config: dict) -> str:
    """Short stable hash of a JSON-serialisable config."""
    return hashlib.sha1(json.dumps({"version": VERSION, **config}, sort_keys=True, default=str).encode()
                        ).hexdigest()[:16]


def write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=str))
    tmp.replace(path)


def save_arrays(directory: Path, arrays: dict[str, np.ndarray], info: dict) -> None:
    """Write `arrays` and `part.json` into `directory` atomically (a temporary folder, then a rename)."""
    tmp = directory.with_name(f".{directory.name}.tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name, array in arrays.items():
        np.save(tmp / f"{name}.npy", array)
    shapes = {name: list(a.shape) for name, a in arrays.items()}
    write_json(tmp / "part.json", {**info, "shapes": shapes})
    shutil.rmtree(directory, ignore_errors=True)
    tmp.rename(directory)


def load_arrays(directory: Path) -> tuple[dict[str, np.ndarray], dict] | None:
    """Memory-map the arrays of a part written by `save_arrays`; None if it is missing or damaged."""
    try:
        info = json.loads((directory / "part.json").read_text())
        arrays = {}
        for name, shape in info["shapes"].items():
            array = np.load(directory / f"{name}.npy", mmap_mode="r", allow_pickle=False)
            if list(array.shape) != shape:
                return None
            arrays[name] = array
        return arrays, info
    except (OSError, ValueError, KeyError, json.JSONDecodeError):
        return None


def clear_temporaries(root: Path) -> None:
    """Remove what an interrupted writer left behind under `root`."""
    for tmp in root.rglob(".*.tmp-*"):
        shutil.rmtree(tmp, ignore_errors=True) if tmp.is_dir() else tmp.unlink(missing_ok=True)
