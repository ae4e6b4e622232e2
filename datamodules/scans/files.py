"""Listing frame files of a directory, with the checks every file-based source shares."""
from __future__ import annotations

from pathlib import Path

from datamodules.errors import DataError
from datamodules.scans.io import FRAME_SUFFIXES


def frame_files(root: Path, key: str = "data.root", suffixes: tuple[str, ...] = FRAME_SUFFIXES) -> list[Path]:
    """Frame files of `root` in name order; a missing or empty directory is a `DataError` naming `key`."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"{root}: no such directory ({key}); point {key} at a folder of scans")
    files = sorted(p for p in root.iterdir() if p.suffix.lower() in suffixes and p.is_file())
    if not files:
        raise DataError(f"{root}: no frame files ({', '.join(suffixes)}) in this directory ({key})")
    suffix_set = {p.suffix.lower() for p in files}
    if len(suffix_set) > 1:
        raise DataError(f"{root}: mixed frame types {sorted(suffix_set)}; keep one type per folder")
    return files
