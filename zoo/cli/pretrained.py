"""`python -m zoo.pretrained`: the shipped models' cards as a table (printed, and in the run directory's
`report.md`, with `metrics.json`); `add=RUN name=NAME summary=...` ships a
trained run: its best checkpoint's weights (float16) and a card from its `metrics.json` (training time,
simulated test FPR95), `provenance.json` (command, commit, machine, date) and checkpoint (data, patch)."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from datamodules.configs import CONFIG_DIR
from datamodules.errors import DataError
from zoo.cli.app import clean_errors, write_outputs
from zoo.descriptors.pretrained import WEIGHTS, cards, save_pretrained, table
from zoo.models.checkpoints import read_checkpoint, resolve_checkpoint

SIMULATOR_LICENCE = "simulated by this project (MIT)"


def _record(run: Path, name: str) -> dict:
    path = run / name
    if not path.is_file():
        raise DataError(f"{path}: missing; add=RUN needs a run directory written by zoo.train")
    return json.loads(path.read_text())


def add(cfg: DictConfig) -> None:
    ckpt_path = resolve_checkpoint(cfg.add)
    run = ckpt_path.parent.parent
    if not cfg.name or not cfg.summary:
        raise DataError("add: give the model a name=NAME and a one-line summary=...")
    metrics, origin = _record(run, "metrics.json"), _record(run, "provenance.json")
    if origin.get("dirty") or not origin.get("commit"):
        warnings.warn(f"{run}: trained from {'uncommitted changes to ' if origin.get('dirty') else 'no checkout of '}"
                      f"commit {origin.get('commit')}; its card cannot name the exact code", stacklevel=2)
    missing = [k for k, record in (("train_seconds", metrics), ("test/fpr95", metrics), ("command", origin),
                                   ("machine", origin), ("date", origin)) if k not in record]
    if missing:
        raise DataError(f"{run}: its records lack {', '.join(missing)}; ship a run trained and tested by zoo.train "
                        "(test=true)")
    ckpt = read_checkpoint(ckpt_path)
    data = ckpt["hyper_parameters"]["data"]
    licence = cfg.licence or (SIMULATOR_LICENCE if data["name"] == "synthetic" else None)
    if licence is None:
        raise DataError(f"licence: {run} trained on data={data['name']}; say under which licence its data are")
    sequences = len(data.get("trained_on", []))
    fields = {"name": cfg.name, "summary": cfg.summary, "command": origin["command"], "commit": origin["commit"],
              "data": f"data={data['name']} (sensor {data.get('sensor', 'unknown')}), {sequences} training and "
                      "validation sequences",
              "licence": licence,
              "trained": {"seconds": metrics["train_seconds"], "machine": origin["machine"], "date": origin["date"]},
              "fpr95": {"simulated_test": metrics["test/fpr95"], **OmegaConf.to_container(cfg.fpr95 or {})}}
    card = save_pretrained(ckpt, fields, fp16=cfg.fp16)
    print(f"added {card.name}: {card.weights} ({card.weights.stat().st_size} bytes) and its card")


@hydra.main(config_path=str(CONFIG_DIR), config_name="pretrained", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    if cfg.add:
        add(cfg)
    shipped = cards().values()
    metrics = {"models": len(shipped), "weight_bytes": sum(c.weights.stat().st_size for c in shipped)}
    write_outputs(cfg.paths.output_dir, metrics, f"# Pretrained models\n\nIn `{WEIGHTS}`; load one with "
                  f"`Descriptor.pretrained(NAME)` or `ckpts=[pretrained:NAME]`.\n\n{table()}\n")
