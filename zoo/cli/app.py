"""What every entry point shares: bad input ends with one clear line, not a traceback."""
from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

from hydra.errors import InstantiationException
from omegaconf import OmegaConf
from omegaconf.errors import MissingMandatoryValue

from datamodules.errors import DataError
from zoo.models.precision import cpu_precision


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
