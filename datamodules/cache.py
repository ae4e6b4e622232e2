"""The extraction cache: one directory per data config, named by a hash of everything that determines
its content, holding memory-mapped arrays and a `meta.json`.

Layout: `<root>/<hash>/<split>/<part>/{<patch arrays>,track,frame,world}.npy + part.json` (one part per
sequence; the patch arrays as `datamodules/storage.py` stores them) and `<root>/<hash>/<split>/pairs/`,
then `meta.json`, written last. Every part and the final `meta.json` are written under a temporary name
(host, pid, random) and renamed, so an interrupted extraction leaves complete parts (reused when it runs
again) and no `meta.json` (so it is never mistaken for a finished cache); runs that share a cache never
remove each other's temporaries. On load every array is opened and its shape checked against the
metadata; a missing, truncated or mismatching file makes the cache invalid, and it is rebuilt. Arrays are
loaded with `allow_pickle=False`.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import time
import uuid
from pathlib import Path

import numpy as np

VERSION = 3  # bump when the cache's content changes for the same config (3: tracks agree pairwise)
DEFAULT_CACHE = Path.home() / ".cache" / "lidar_zoo"  # where no cache_dir is given


def config_hash(config: dict) -> str:
    """Short stable hash of a JSON-serialisable config."""
    return hashlib.sha1(json.dumps({"version": VERSION, **config}, sort_keys=True, default=str).encode()
                        ).hexdigest()[:16]


def _temporary(path: Path) -> Path:
    """A sibling name no other writer uses, on any host: `.NAME.tmp-HOST-PID-RANDOM`."""
    return path.with_name(f".{path.name}.tmp-{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}")


def write_json(path: Path, data: dict) -> None:
    write_bytes(path, json.dumps(data, indent=2, sort_keys=True, default=str).encode())


def write_bytes(path: Path, data: bytes) -> None:
    """`data` into `path` atomically: a temporary sibling, then a rename (readers never see half a file)."""
    tmp = _temporary(path)
    tmp.write_bytes(data)
    tmp.replace(path)


def save_arrays(directory: Path, arrays: dict[str, np.ndarray], info: dict) -> None:
    """Write `arrays` and `part.json` into `directory` atomically (a temporary folder, then a rename). Where
    another process has meanwhile written a valid `directory` (runs sharing a cache), its copy is kept."""
    tmp = _temporary(directory)
    tmp.mkdir(parents=True)
    for name, array in arrays.items():
        np.save(tmp / f"{name}.npy", array)
    shapes = {name: list(a.shape) for name, a in arrays.items()}
    write_json(tmp / "part.json", {**info, "shapes": shapes})
    if directory.exists() and load_arrays(directory) is None:
        shutil.rmtree(directory, ignore_errors=True)  # a damaged copy
    try:
        tmp.rename(directory)
    except OSError:  # a valid copy appeared in between
        shutil.rmtree(tmp, ignore_errors=True)
        if load_arrays(directory) is None:
            raise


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


def _abandoned(tmp: Path) -> bool:
    """Whether a temporary's writer is gone: a dead process of this host, or a day old."""
    writer = tmp.name.rpartition(".tmp-")[2].rpartition("-")[0]  # HOST-PID
    host, _, pid = writer.rpartition("-")
    if host == socket.gethostname() and pid.isdigit():
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False
    return time.time() - tmp.stat().st_mtime > 86400 or not host


def clear_temporaries(root: Path) -> None:
    """Remove what interrupted writers left behind under `root` (never a live writer's temporary)."""
    for tmp in root.rglob(".*.tmp-*"):
        if _abandoned(tmp):
            shutil.rmtree(tmp, ignore_errors=True) if tmp.is_dir() else tmp.unlink(missing_ok=True)
