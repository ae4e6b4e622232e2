"""What every entry point shares: bad input ends with one clear line, not a traceback."""
from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from pathlib import Path

from hydra.errors import InstantiationException

from datamodules.errors import DataError


def clean_errors(task: Callable) -> Callable:
    """Wrap a Hydra task function: a `DataError` (also one raised while Hydra instantiates a config)
    prints `error: <message>` and exits with status 2."""

    @functools.wraps(task)
    def wrapper(*args, **kwargs):
        try:
            return task(*args, **kwargs)
        except (DataError, InstantiationException) as err:
            cause = err if isinstance(err, DataError) else err.__cause__
            if not isinstance(cause, DataError):
                raise
            print(f"error: {cause}", file=sys.stderr)
            sys.exit(2)

    return wrapper


def write_outputs(run_dir: str | Path, metrics: dict[str, float], report: str) -> None:
    """The output contract: `metrics.json` (flat name -> number) and `report.md`; the report is printed."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    (run_dir / "report.md").write_text(report)
    print(report)
