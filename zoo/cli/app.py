"""What every entry point shares: bad input ends with one clear line, not a traceback."""
from __future__ import annotations

import functools
import json
import math
import platform
import shlex
import subprocess
import sys
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path

import torch
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from omegaconf import OmegaConf
from omegaconf.errors import MissingMandatoryValue

from datamodules.errors import DataError
from zoo.models.precision import cpu_precision

REPO = Path(__file__).resolve().parents[2]  # the checkout, where the package runs from one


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


def write_outputs(run_dir: str | Path, metrics: dict[str, float], report: str, origin: dict | None = None) -> None:
    """The output contract: `metrics.json` (flat name -> number; null where a value could not be computed),
    `report.md` and `provenance.json` (`origin`, taken when the run started; None: `provenance()` now); the
    report is printed."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    finite = {k: v if not isinstance(v, float) or math.isfinite(v) else None for k, v in metrics.items()}
    (run_dir / "metrics.json").write_text(json.dumps(finite, indent=2, allow_nan=False) + "\n")
    (run_dir / "report.md").write_text(report)
    (run_dir / "provenance.json").write_text(json.dumps(origin or provenance(), indent=2) + "\n")
    print(report)


def cpu_model() -> str:
    """The CPU's model name (Linux), else the architecture."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def machine() -> str:
    """The CPU and the threads torch uses, as reports name the machine."""
    return f"{cpu_model()}, {torch.get_num_threads()} threads"


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance() -> dict:
    """Where a run's outputs come from: the command (the entry point and its overrides, quoted for a shell),
    the git commit of the code (None outside its checkout) and whether the checkout differed from it
    (untracked files that git does not ignore count), the machine, the date."""
    if HydraConfig.initialized():
        job = HydraConfig.get().job.name
        command = shlex.join(["python", "-m", f"zoo.{job}", *HydraConfig.get().overrides.task])
    else:
        command = shlex.join(sys.argv)
    inside = _git("rev-parse", "--show-toplevel") == str(REPO)  # the package's own checkout, not one around it
    commit = _git("rev-parse", "HEAD") if inside else None
    status = _git("status", "--porcelain") if commit else None
    dirty = None if status is None else bool(status)
    return {"command": command, "commit": commit, "dirty": dirty,
            "machine": machine(), "torch": torch.__version__,
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds")}


OmegaConf.register_new_resolver("cpu_precision", cpu_precision, replace=True)
