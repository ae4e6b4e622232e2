"""The descriptors an entry point compares: every checkpoint (`ckpts`: files, run or multirun
directories; an entry that is itself a list is one `Ensemble` of the checkpoints it holds) and every
handcrafted method (`handcrafted`, within `radius`), by display name."""
from __future__ import annotations

from pathlib import Path

from omegaconf import ListConfig

from datamodules.errors import DataError
from datamodules.params import check_choices
from datamodules.patches import CHANNELS, PatchParams
from zoo.descriptors.base import Descriptor
from zoo.descriptors.ensemble import Ensemble
from zoo.descriptors.learned import LearnedDescriptor
from zoo.descriptors.pretrained import is_pretrained
from zoo.models.checkpoints import best_checkpoints, resolve_checkpoint
from zoo.registry import HANDCRAFTED


def checkpoint_files(entries: list[str]) -> list[Path]:
    """Checkpoint paths from files, run directories (or their `checkpoints/`) and multirun directories
    (every run below a directory)."""
    files = []
    for entry in entries:
        path = Path(entry)
        found = best_checkpoints(path) if path.is_dir() else [resolve_checkpoint(path)]
        if not found:
            raise DataError(f"{path}: no checkpoints/best.ckpt below this directory (ckpts)")
        files += found
    return files


def method_name(d: Descriptor) -> str:
    """'DenseNet+MetricHead', with the channels where not both, the patch frame where not `view` and the
    cubes where not the paper's single 1.6 m one (the default's: 'DenseNet+MetricHead (1.6+4 m cubes)');
    'Ensemble[...]' of its members' names; a handcrafted one's name."""
    if isinstance(d, Ensemble):
        return "Ensemble[" + ", ".join(method_name(m) for m in d.members) + "]"
    if d.patch is None:  # handcrafted
        return d.name
    notes = [] if len(d.channels) == len(CHANNELS) else [f"{'+'.join(d.channels)} only"]
    notes += [] if d.patch.frame == "view" else [f"{d.patch.frame} frame"]
    if d.patch.cubes != (PatchParams.cube_size,):
        notes += [f"{'+'.join(f'{c:g}' for c in d.patch.cubes)} m cube{'s' if len(d.patch.cubes) > 1 else ''}"]
    return d.name + (f" ({', '.join(notes)})" if notes else "")


def _add_learned(out: dict[str, Descriptor], files: dict[str, list[Path]], paths: list[Path], ensemble: bool) -> None:
    """Adds the checkpoint at `paths`, or the `ensemble` of the checkpoints there, to `out` and `files`
    under its display name."""
    if ensemble and len(paths) < 2:
        raise DataError(f"ckpts: the list entry {[str(p) for p in paths]} holds {len(paths)} checkpoint; "
                        "an ensemble needs two or more")
    members = [LearnedDescriptor.from_checkpoint(path) for path in paths]
    d = Ensemble(members) if ensemble else members[0]
    name = method_name(d)
    if name in out:  # the same model type twice: tell the rows apart by run directory
        name = f"{name} [{', '.join(str(p) if is_pretrained(p) else str(p.parent.parent) for p in paths)}]"
    out[name], files[name] = d, paths


def descriptors(ckpts: list[str | list[str]], handcrafted: list[str],
                radius: float) -> tuple[dict[str, Descriptor], dict[str, list[Path]]]:
    """Display name -> descriptor (checkpoints first), and the checkpoint files of each learned one."""
    check_choices(handcrafted, HANDCRAFTED.names(), "handcrafted")
    out: dict[str, Descriptor] = {}
    files: dict[str, list[Path]] = {}
    for entry in ckpts:
        if isinstance(entry, (list, tuple, ListConfig)):
            _add_learned(out, files, checkpoint_files([str(e) for e in entry]), ensemble=True)
        else:
            for path in checkpoint_files([str(entry)]):
                _add_learned(out, files, [path], ensemble=False)
    for method in handcrafted:
        out[method.upper()] = Descriptor.handcrafted(method, radius=radius)
    if not out:
        raise DataError("no method to compare: give ckpts=[RUN,...] and/or handcrafted=[fpfh,shot,3dsc]")
    return out, files


def checkpoint_note(files: dict[str, list[Path]]) -> str:
    """A report's paragraph naming each learned method's checkpoints ('' where there is none)."""
    if not files:
        return ""
    return "\nCheckpoints: " + "; ".join(f"{name} " + ", ".join(f"`{p}`" for p in paths)
                                          for name, paths in files.items()) + ".\n"
