"""Reading checkpoints safely: `torch.load(weights_only=True)`, project-only targets, clear mismatches."""
from __future__ import annotations

import pickle
from pathlib import Path

import torch

from datamodules.errors import DataError
from zoo.module import DescriptorModule


def read_checkpoint(path: str | Path) -> dict:
    """The checkpoint dict, loaded without running any code from the file."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: checkpoint not found; give the path of a .ckpt written by zoo.train")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, pickle.UnpicklingError, EOFError, ValueError) as err:
        raise DataError(f"{path}: not a readable checkpoint ({str(err).splitlines()[0]})") from None
    if not isinstance(ckpt, dict) or "hyper_parameters" not in ckpt or "state_dict" not in ckpt:
        raise DataError(f"{path}: not a zoo checkpoint (no hyper-parameters or weights)")
    return ckpt


def describe(hparams: dict) -> str:
    """'densenet + metric'-style name of the model a checkpoint holds."""
    return "+".join(str(hparams[k]["_target_"]).rsplit(".", 1)[-1] for k in ("backbone", "head"))


def load_module(path: str | Path) -> DescriptorModule:
    """The trained module of a checkpoint, in eval mode."""
    ckpt = read_checkpoint(path)
    module = DescriptorModule(**ckpt["hyper_parameters"])
    try:
        module.load_state_dict(ckpt["state_dict"])
    except RuntimeError as err:
        raise DataError(f"{path}: weights do not fit its own model config ({describe(ckpt['hyper_parameters'])}):"
                        f" {str(err).splitlines()[0]}") from None
    return module.eval()


def check_resume(path: str | Path, module: DescriptorModule) -> None:
    """A run may resume a checkpoint only of the same model."""
    saved = read_checkpoint(path)["hyper_parameters"]
    mine = module.hparams
    for key in ("backbone", "head", "in_channels"):
        if saved.get(key) != mine.get(key):
            raise DataError(f"{path}: checkpoint of {describe(saved)} with in_channels={saved.get('in_channels')}, "
                            f"but this run builds {describe(mine)} with in_channels={mine.get('in_channels')} "
                            f"({key} differs); pick the matching backbone/head/data.channels or drop ckpt_path")
