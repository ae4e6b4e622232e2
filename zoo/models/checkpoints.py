"""Reading checkpoints safely: `torch.load(weights_only=True)`, models named through the registries (never
an import path), weights checked against the model their config builds."""
from __future__ import annotations

import pickle
import warnings
from dataclasses import asdict
from pathlib import Path

import torch

from datamodules.errors import DataError
from datamodules.keypoints import KeypointParams
from datamodules.params import config_params
from datamodules.patches import CHANNELS, PatchParams
from zoo.models.mining import MiningParams
from zoo.models.module import DescriptorModule
from zoo.registry import BACKBONES, HEADS

MODEL_KEYS = ("backbone", "head", "in_channels", "channels", "data")  # what loading builds; never the optimizer
OLDER_ZOO = "lidar-descriptor-zoo 0.1.0"  # the last version that reads checkpoints of the layouts refused here


def best_checkpoints(directory: Path) -> list[Path]:
    """The `best.ckpt` of a run's `checkpoints/` directory, or of every run below `directory`."""
    if (directory / "best.ckpt").is_file():
        return [directory / "best.ckpt"]
    return sorted(directory.rglob("checkpoints/best.ckpt"))


def resolve_checkpoint(path: str | Path) -> Path:
    """A `.ckpt` file, a run directory (its `checkpoints/best.ckpt`), a run's `checkpoints/` directory or a
    multirun directory holding exactly one run."""
    path = Path(path)
    if path.is_dir():
        found = best_checkpoints(path)
        if len(found) != 1:
            runs = f"{len(found)} runs" if found else "no checkpoints/best.ckpt"
            raise DataError(f"{path}: {runs} below this directory; give one run directory, its checkpoints/ or "
                            "a .ckpt file")
        return found[0]
    return path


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


def default_data_info(channels: list[str] | None = None) -> dict:
    """The data description of a model built without one (untrained, as in benchmarks): the default patch
    definition, keypoint sampling and channels."""
    return {"name": "unknown", "sensor": "unknown", "patch": asdict(PatchParams()),
            "keypoints": asdict(KeypointParams()), "channels": list(channels or CHANNELS), "trained_on": []}


def _older(path: str | Path, what: str) -> DataError:
    return DataError(f"{path}: {what}, as zoo versions up to {OLDER_ZOO} wrote; load it with {OLDER_ZOO} "
                     "or retrain it")


def model_config(hparams: dict, path: str | Path) -> dict:
    """The model's hyper-parameters (`MODEL_KEYS`), naming registered entries; a checkpoint that names a class
    by import path, or records no data description, is refused (nothing is imported)."""
    config = {k: hparams[k] for k in MODEL_KEYS if k in hparams}
    for key in ("backbone", "head"):
        if "_target_" in (config.get(key) or {}):
            raise _older(path, f"its {key} is named by import path ({config[key]['_target_']!r}), not by a "
                               "registered name")
    if config.get("data") is None:
        raise _older(path, "it records no data description (patch definition, keypoint sampling, channels)")
    data = config["data"]
    if not (isinstance(data, dict) and all(isinstance(data.get(k), dict) for k in ("patch", "keypoints"))
            and isinstance(data.get("channels"), list)):
        raise DataError(f"{path}: its data description lacks patch, keypoints or channels; not a zoo checkpoint")
    try:
        PatchParams(**data["patch"]), KeypointParams(**data["keypoints"])
    except (TypeError, DataError) as err:
        raise DataError(f"{path}: its recorded patch or keypoint settings are invalid ({err})") from None
    return config


def describe(config: dict) -> str:
    """'DenseNet+MetricHead'-style name of the model of a `model_config`."""
    return "+".join(registry.get(config[key]["name"], key).__name__ for key, registry in (("backbone", BACKBONES),
                                                                                           ("head", HEADS)))


def load_module(path: str | Path) -> DescriptorModule:
    """The trained module of a checkpoint (as `resolve_checkpoint` finds it), in eval mode."""
    path = resolve_checkpoint(path)
    ckpt = read_checkpoint(path)
    module = DescriptorModule(**model_config(ckpt["hyper_parameters"], path))
    state = ckpt["state_dict"]
    check_unused_last_conv(path, module, state)
    check_weights(path, module, state)
    module.load_state_dict(state)
    return module.eval()


def _listed(keys: set[str] | list[str], at_most: int = 4) -> str:
    keys = sorted(keys)
    return ", ".join(keys[:at_most]) + (f" and {len(keys) - at_most} more" if len(keys) > at_most else "")


def check_unused_last_conv(path: str | Path, module: DescriptorModule, state: dict[str, torch.Tensor]) -> None:
    """A hinge model has no last conv (its head replaces it); older hinge checkpoints kept one, unused."""
    if not module.head.uses_last_conv and any(k.startswith("backbone.last.") for k in state):
        raise _older(path, "a hinge checkpoint that keeps the unused last conv of its backbone")


def check_weights(path: str | Path, module: DescriptorModule, state: dict[str, torch.Tensor]) -> None:
    """A checkpoint's weights must be those of the model its config builds: the same names and shapes. A
    mismatch names the weights, as code that changed a model since its checkpoint was written causes it."""
    own = module.state_dict()
    missing, unexpected = own.keys() - state.keys(), state.keys() - own.keys()
    shapes = [f"{k} {tuple(state[k].shape)} (model: {tuple(own[k].shape)})"
              for k in sorted(own.keys() & state.keys()) if state[k].shape != own[k].shape]
    problems = ([f"missing {_listed(missing)}"] if missing else []) + (
        [f"not in the model {_listed(unexpected)}"] if unexpected else []) + (
        [f"other shapes {_listed(shapes)}"] if shapes else [])
    if problems:
        raise DataError(f"{path}: weights do not fit its own model config ({module.name}): {'; '.join(problems)}. "
                        "Probably its model's code has changed since the checkpoint was written: retrain it, or load it "
                        "with the zoo that trained it")


def check_resume(path: str | Path, module: DescriptorModule) -> None:
    """Refuses a checkpoint of another model; warns where it recorded other `mining` settings (the remaining
    steps mine as this run is configured). Checkpoints that recorded no `mining` are not compared."""
    ckpt = read_checkpoint(path)
    hparams = ckpt["hyper_parameters"]
    saved = model_config(hparams, path)
    mine = module.hparams
    check_unused_last_conv(path, module, ckpt["state_dict"])
    for key in ("backbone", "head", "in_channels"):
        if saved.get(key) != mine.get(key):
            raise DataError(f"{path}: checkpoint of {describe(saved)} with in_channels={saved.get('in_channels')}, "
                            f"but this run builds {describe(mine)} with in_channels={mine.get('in_channels')} "
                            f"({key} differs); pick the matching backbone/head/data.channels/data.patch.scales or "
                            "drop ckpt_path")
    if hparams.get("mining") is not None:
        if "candidates" not in hparams["mining"]:
            raise _older(path, "its mining settings lack mining.candidates")
        saved_mining = config_params(MiningParams, hparams["mining"], f"{path}: mining")
        if saved_mining != module.mining:
            warnings.warn(f"{path}: trained with {saved_mining}, resumed with {module.mining}; set mining.* as "
                          "the checkpoint's to go on mining as it did", stacklevel=2)
