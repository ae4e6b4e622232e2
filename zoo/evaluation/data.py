"""What an evaluation runs on: the data config read for evaluation, and the checks that a checkpoint fits it."""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict

from datamodules.datamodule import PatchPairDataModule
from datamodules.errors import DataError
from zoo.descriptors.learned import LearnedDescriptor


def evaluation_data(cfg: DictConfig) -> PatchPairDataModule:
    """The DataModule of a data config for evaluation; a folder or a bag (one sequence split by spans for
    training) is evaluated whole."""
    if "parts" in cfg:
        raise DataError(f"data={cfg.get('name')} mixes several sources and is for training; evaluate on one: "
                        "data=synthetic|folder|rosbag|kitti with its settings")
    whole = {"folder": "root", "rosbag": "path"}.get(cfg.get("name"))
    if whole:
        with open_dict(cfg):
            cfg.sequences = {"train": [], "val": [], "test": [cfg[whole]]}
    return instantiate(cfg)


def check_patch(d: LearnedDescriptor, dm: PatchPairDataModule, path: Path, cached: bool = False) -> None:
    """The data config must select the keypoints the checkpoint was trained on, with its patch definition
    but for `scales` and `frame` (the checkpoint cuts its own patches; the frame only turns the cube its
    points are counted in, so models of every frame are scored on one set of pairs); `cached` (the data's
    cached patches are fed to the checkpoint): those too."""
    def text(value) -> str:  # as written on the command line
        return f"[{','.join(f'{v:g}' for v in value)}]" if isinstance(value, tuple) else str(value)

    mine, theirs = asdict(dm.patch), asdict(d.patch)
    for key, value in mine.items():
        if theirs[key] != value and (cached or key not in ("scales", "frame")):
            trained = text(theirs[key])
            raise DataError(f"data.patch.{key}={text(value)}, but {path} was trained with {key}={trained}; "
                            f"evaluate it with data.patch.{key}={trained}")


def overlapping_frames(d: LearnedDescriptor, dm: PatchPairDataModule) -> list[str]:
    """Test sequences (with spans) that the checkpoint also trained or validated on."""
    seen = []
    for test in dm.sequence_records("test"):
        for trained in d.data.get("trained_on", []):
            same = all(trained[k] == test[k] for k in ("source", "source_kwargs", "id"))
            (a, b), (c, e) = trained["span"], test["span"]
            if same and a < e and c < b:
                seen.append(f"{test['id']} span [{max(a, c):g}, {min(b, e):g}]")
    return seen
