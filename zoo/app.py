"""What every entry point shares: bad input ends with one clear line, not a traceback."""
from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import MissingMandatoryValue

from datamodules.datamodule import PatchPairDataModule
from datamodules.errors import DataError
from zoo.precision import cpu_precision


def clean_errors(task: Callable) -> Callable:
    """Wrap a Hydra task function: a `DataError` or a mandatory config value not given (`???`), also
    one raised while Hydra instantiates a config, prints `error: <message>` and exits with status 2."""

    @functools.wraps(task)
    def wrapper(*args, **kwargs):
        try:
            return task(*args, **kwargs)
        except (DataError, InstantiationException, MissingMandatoryValue) as err:
            cause = err.__cause__ if isinstance(err, InstantiationException) else err
            if isinstance(cause, MissingMandatoryValue):
                cause = DataError(f"{cause.full_key}: no value given; set it ({cause.full_key}=...)")
            elif not isinstance(cause, DataError):
                raise
            print(f"error: {cause}", file=sys.stderr)
            sys.exit(2)

    return wrapper


def check_choices(values, choices, key: str) -> None:
    """Every entry of `values` must be one of `choices` (config key `key`)."""
    unknown = [v for v in values if v not in choices]
    if unknown:
        raise DataError(f"{key}: unknown {unknown}; choose from {', '.join(choices)}")


def evaluation_data(cfg: DictConfig) -> PatchPairDataModule:
    """The DataModule of a data config for evaluation; a folder (one sequence split by spans for training)
    is evaluated whole."""
    if "parts" in cfg:
        raise DataError(f"data={cfg.get('name')} mixes several sources and is for training; evaluate on one: "
                        "data=synthetic|folder|kitti with its settings")
    if cfg.get("name") == "folder":
        with open_dict(cfg):
            cfg.sequences = {"train": [], "val": [], "test": [cfg.root]}
    return instantiate(cfg)


def write_outputs(run_dir: str | Path, metrics: dict[str, float], report: str) -> None:
    """The output contract: `metrics.json` (flat name -> number; null where a value could not be computed)
    and `report.md`; the report is printed."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    finite = {k: v if not isinstance(v, float) or math.isfinite(v) else None for k, v in metrics.items()}
    (run_dir / "metrics.json").write_text(json.dumps(finite, indent=2, allow_nan=False) + "\n")
    (run_dir / "report.md").write_text(report)
    print(report)


OmegaConf.register_new_resolver("cpu_precision", cpu_precision, replace=True)
