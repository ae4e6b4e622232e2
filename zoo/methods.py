"""The descriptors an entry point compares: every checkpoint (`ckpts`: files, run or multirun
directories) and every handcrafted method (`handcrafted`, within `radius`), by display name."""
from __future__ import annotations

from pathlib import Path

from datamodules.errors import DataError
from datamodules.patches import CHANNELS
from zoo.api import Descriptor
from zoo.app import check_choices
from zoo.checkpoints import resolve_checkpoint
from zoo.learned import LearnedDescriptor
from zoo.registry import HANDCRAFTED


def checkpoint_files(entries: list[str]) -> list[Path]:
    """Checkpoint paths from files and run or multirun directories (every run below a directory)."""
    files = []
    for entry in entries:
        path = Path(entry)
        found = sorted(path.rglob("checkpoints/best.ckpt")) if path.is_dir() else [resolve_checkpoint(path)]
        if not found:
            raise DataError(f"{path}: no checkpoints/best.ckpt below this directory (ckpts)")
        files += found
    return files


def method_name(d: LearnedDescriptor) -> str:
    """'DenseNet+MetricHead', with the channels where not both and the patch frame where not `view`."""
    notes = [] if len(d.channels) == len(CHANNELS) else [f"{'+'.join(d.channels)} only"]
    notes += [] if d.patch.frame == "view" else [f"{d.patch.frame} frame"]
    return d.name + (f" ({', '.join(notes)})" if notes else "")


def descriptors(ckpts: list[str], handcrafted: list[str], radius: float) -> tuple[dict[str, Descriptor], dict[str, Path]]:
    """Display name -> descriptor (checkpoints first), and the checkpoint file of each learned one."""
    check_choices(handcrafted, HANDCRAFTED.names(), "handcrafted")
    out: dict[str, Descriptor] = {}
    files: dict[str, Path] = {}
    for path in checkpoint_files(ckpts):
        d = LearnedDescriptor.from_checkpoint(path)
        name = method_name(d)
        if name in out:  # the same model type twice: tell the rows apart by run directory
            name = f"{name} [{path.parent.parent}]"
        out[name], files[name] = d, path
    for method in handcrafted:
        out[method.upper()] = Descriptor.handcrafted(method, radius=radius)
    if not out:
        raise DataError("no method to compare: give ckpts=[RUN,...] and/or handcrafted=[fpfh,shot,3dsc]")
    return out, files


def checkpoint_note(files: dict[str, Path]) -> str:
    """A report's paragraph naming each learned method's checkpoint ('' where there is none)."""
    if not files:
        return ""
    return "\nCheckpoints: " + "; ".join(f"{name} `{path}`" for name, path in files.items()) + ".\n"
