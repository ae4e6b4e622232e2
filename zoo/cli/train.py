"""`python -m zoo.train`: fit a descriptor, then test its best checkpoint on the fixed test pairs
(the in-memory weights where none was saved, as with `fast_dev_run`).

Writes into the run directory `metrics.json` (test/fpr95, test/auc, val/fpr95_best, params,
train_seconds, ...), `report.md`, `roc.png`, `checkpoints/best.ckpt` and `last.ckpt`, and TensorBoard
logs. `ckpt_path=` resumes a run. Sweeps are Hydra multiruns:
`python -m zoo.train -m backbone=densenet,matchnet,resnet8 head=metric,hinge`.
"""
from __future__ import annotations

import time
from pathlib import Path

import hydra
import lightning as L
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from datamodules.configs import CONFIG_DIR
from datamodules.datamodule import PatchPairDataModule
from datamodules.errors import DataError
from datamodules.mix import MixDataModule
from zoo.cli.allocator import keep_freed_memory
from zoo.cli.app import clean_errors, provenance, write_outputs
from zoo.models.checkpoints import check_resume
from zoo.models.module import DescriptorModule
from zoo.models.step_times import StepTimes
from zoo.plots import roc_figure


def build_module(cfg: DictConfig, in_channels: int, channels: list[str], data: dict | None = None
                 ) -> DescriptorModule:
    """The configured model; `data` is what its checkpoint records of the training data."""
    def plain(node):
        return None if node is None else OmegaConf.to_container(node, resolve=True)

    return DescriptorModule(backbone=plain(cfg.backbone), head=plain(cfg.head), in_channels=in_channels,
                            optimizer=plain(cfg.optimizer), scheduler=plain(cfg.scheduler), channels=channels,
                            data=data, mining=plain(cfg.get("mining")))


def check_schedule(trainer: DictConfig) -> None:
    """Steps after the last validation would be neither validated nor checkpointed: with validation every
    `val_check_interval` steps across epochs, `max_steps` must be a multiple of it."""
    steps, every = trainer.get("max_steps", -1), trainer.get("val_check_interval")
    if trainer.get("check_val_every_n_epoch", 1) is None and isinstance(every, int) and steps > 0 and steps % every:
        raise DataError(f"trainer.max_steps={steps} is not a multiple of trainer.val_check_interval={every}: the "
                        f"last {steps % every} steps would never be validated or saved; make it one (e.g. "
                        f"trainer.val_check_interval={_divisor(steps, every)})")


def _divisor(steps: int, near: int) -> int:
    """The divisor of `steps` closest to `near`."""
    return min((d for d in range(1, steps + 1) if steps % d == 0), key=lambda d: abs(d - near))


def train(cfg: DictConfig) -> dict[str, float]:
    """Fit and test as configured; returns the metrics written to metrics.json."""
    check_schedule(cfg.trainer)
    origin = provenance()  # the code and checkout as the run starts, not as it ends
    L.seed_everything(cfg.seed, workers=True)
    run_dir = Path(cfg.paths.output_dir)
    dm: PatchPairDataModule | MixDataModule = instantiate(cfg.data)
    module = build_module(cfg, dm.in_channels, list(dm.channels), dm.model_data(cfg.sensor.name))
    if cfg.ckpt_path:
        check_resume(cfg.ckpt_path, module)
    if cfg.compile:
        module.compile_training()
    callbacks = [instantiate(c) for c in cfg.callbacks.values() if c is not None]  # callbacks.X=null: off
    loggers = [instantiate(c) for c in cfg.logger.values()]
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers)
    start = time.perf_counter()
    trainer.fit(module, datamodule=dm, ckpt_path=cfg.ckpt_path, weights_only=True)
    train_seconds = time.perf_counter() - start
    params = sum(p.numel() for p in module.parameters())
    metrics = {"params": params, "params/backbone": sum(p.numel() for p in module.backbone.parameters()),
               "descriptor_size": module.descriptor_size, "train_seconds": train_seconds,
               "steps": trainer.global_step,
               "train_pairs_per_s": 2 * dm.batch_size * trainer.global_step * trainer.world_size / train_seconds,
               "val/fpr95_best": float(module.val_fpr95_best.compute())}
    for callback in callbacks:
        if isinstance(callback, StepTimes):
            metrics |= callback.summary()
    if cfg.test:  # on every rank: the test loop is distributed like the others
        best = trainer.checkpoint_callback.best_model_path if trainer.checkpoint_callback else ""
        # fast_dev_run saves no checkpoint: then the in-memory weights are tested
        trainer.test(module, datamodule=dm, ckpt_path=best or None, weights_only=True)
        metrics |= {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("test/")}
        if module.test_curve is not None:
            name = module.name
            roc_figure({name: module.test_curve}, {name: metrics["test/fpr95"]}).savefig(run_dir / "roc.png", dpi=100)
    if trainer.is_global_zero:
        write_outputs(run_dir, metrics, report(cfg, dm, metrics), origin)
    return metrics


def report(cfg: DictConfig, dm: PatchPairDataModule | MixDataModule, metrics: dict[str, float]) -> str:
    rows = "\n".join(f"| {k} | {v:.4g} |" for k, v in metrics.items())
    test = (f"test FPR95 {100 * metrics['test/fpr95']:.2f} %, AUC {metrics['test/auc']:.4f}\n\n![ROC](roc.png)\n"
            if "test/fpr95" in metrics else "no test run\n")
    return (f"# Training: {cfg.backbone.name} + {cfg.head.name} on {dm.name} (channels {', '.join(dm.channels)})"
            f"\n\n{test}\n| metric | value |\n|---|---|\n{rows}\n\n"
            f"checkpoints: `checkpoints/best.ckpt`, `checkpoints/last.ckpt`; "
            f"TensorBoard: `tensorboard --logdir {Path(cfg.paths.output_dir).parent}`\n")


@hydra.main(config_path=str(CONFIG_DIR), config_name="train", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> float:
    torch.set_float32_matmul_precision("high")
    if cfg.keep_freed_memory:  # for the rest of the process, as the line above
        keep_freed_memory()
    return train(cfg).get("test/fpr95", float("nan"))


if __name__ == "__main__":
    main()
