"""`DescriptorModule`: one LightningModule for every backbone x head — a Siamese network (both patches
of a pair go through the same weights) whose head scores the pair.

It is built from plain config dicts: `backbone` and `head` name a registry entry (`name: densenet`)
with its keyword arguments (the model adds the input channels, to a backbone that takes it the patch's
scale count, and to a head that takes it the backbone's tower count: `zoo.registry.Registry.build`);
`data` describes the patches it was trained on (what `Descriptor.describe` needs); `mining` sets the
in-batch hard negatives of training (`zoo.models.mining`). All are saved as hyper-parameters, so a checkpoint
rebuilds its model from names alone. The optimizer and scheduler are `torch.optim` classes named exactly
(`torch.optim.Adam`), checked before Hydra instantiates them; they are never built from a checkpoint
that is only loaded.
"""
from __future__ import annotations

import warnings
from collections.abc import Callable

import lightning as L
import numpy as np
import torch
from hydra.utils import instantiate
from lightning.pytorch.loggers import TensorBoardLogger
from torch import nn
from torch._dynamo.exc import BackendCompilerFailed
from torchmetrics import MinMetric
from torchmetrics.classification import BinaryAUROC, BinaryROC

from datamodules.batches import IndexedPatch, Pairs, PlacedPairs, PositivePairs
from datamodules.datasets import PairPatches
from datamodules.errors import DataError
from datamodules.params import config_params
from datamodules.patches import CHANNELS, PatchParams, channel_names
from zoo.models.metrics import FPR95
from zoo.models.mining import MiningParams, mined_loss, shuffled_negatives
from zoo.plots import patch_pairs_figure, roc_figure
from zoo.registry import BACKBONES, HEADS

TEST_SCORE_PAIRS = 16384  # test pairs scored at once from the descriptors: bounds memory
OPTIM_CLASSES = {"optimizer": (torch.optim, torch.optim.Optimizer),
                 "scheduler": (torch.optim.lr_scheduler, torch.optim.lr_scheduler.LRScheduler)}


def _targets(value) -> list[str]:
    """Every `_target_` at any depth of a config."""
    if isinstance(value, dict):
        return [str(v) for k, v in value.items() if k == "_target_"] + [t for v in value.values() for t in _targets(v)]
    if isinstance(value, (list, tuple)):
        return [t for v in value for t in _targets(v)]
    return []


def check_optim_target(config: dict | None, key: str) -> None:
    """`config._target_` must name a class of `torch.optim` (or its lr_scheduler module) exactly: no
    attribute walk (`torch.optim.sgd.torch.save`) and no nested targets."""
    if config is None:
        return
    module, base = OPTIM_CLASSES[key]
    target = str(config.get("_target_", ""))
    prefix, _, name = target.rpartition(".")
    cls = getattr(module, name, None)
    nested = len(_targets(config)) > 1
    if prefix != module.__name__ or not (isinstance(cls, type) and issubclass(cls, base)) or nested:
        raise DataError(f"{key}: refusing to instantiate {target!r}; name a class of {module.__name__} "
                        f"(e.g. {module.__name__}.{'Adam' if key == 'optimizer' else 'OneCycleLR'})")


class DescriptorModule(L.LightningModule):
    def __init__(self, backbone: dict, head: dict, in_channels: int = 2, optimizer: dict | None = None,
                 scheduler: dict | None = None, channels: list[str] | None = None, figure_pairs: int = 8,
                 data: dict | None = None, mining: dict | None = None):
        """`data`: the patch definition, keypoint sampling, sensor and training frames (see
        `PatchPairDataModule.model_data`), recorded for `Descriptor.describe` and `zoo.eval`; `mining`: the
        in-batch hard negatives (`zoo.models.mining.MiningParams`; None: its defaults)."""
        super().__init__()
        check_optim_target(optimizer, "optimizer")
        check_optim_target(scheduler, "scheduler")
        self.save_hyperparameters()
        self.mining = config_params(MiningParams, mining or {}, "mining")
        if data and "patch" in data:  # the patch's scales, for a backbone that takes them (towers)
            scales = len(PatchParams(**data["patch"]).scales)
        else:  # channels are scale-major (datamodules/patches.py)
            scales = max(1, in_channels // len(channels or CHANNELS))
        self.backbone = BACKBONES.build(backbone, "backbone", {"scales": scales}, in_channels=in_channels)
        trunk_size, descriptor_size = self.backbone.shapes()
        self.head = HEADS.build(head, "head", {"towers": self.backbone.towers},
                                descriptor_size=descriptor_size, trunk_size=trunk_size)
        if not self.head.uses_last_conv:  # replaced by the head's layers: no unused weights (DDP needs all used)
            self.backbone.last = nn.Identity()
        self.val_fpr95, self.test_fpr95 = FPR95(), FPR95()
        self.val_auc, self.test_auc = BinaryAUROC(), BinaryAUROC()
        self.val_roc, self.test_roc = BinaryROC(), BinaryROC()
        self.test_curve: tuple[np.ndarray, np.ndarray] | None = None
        self._test_descriptors: list[tuple[torch.Tensor, torch.Tensor]] = []  # (item index, descriptors) per batch
        self._test_items: PairPatches | None = None  # the test dataset, set at the test epoch's start
        self.val_fpr95_best = MinMetric()
        self._figure_batch: tuple | None = None
        self._train_trunk = None  # the trunk's forward compiled for training steps (compile_training)
        self.to(memory_format=torch.channels_last)  # ~1.4x faster convolutions on CPU

    def compile_training(self) -> None:
        """Run the training steps' trunk through `torch.compile` (Inductor fuses its BatchNorms, ReLUs and
        pools, forward and backward: DenseNet steps 1.2-1.4x faster on a 2-core CPU after ~20 s of compiling).
        Validation, test and inference stay eager; so do backbones whose steps it slows (`Backbone.compiles`:
        MatchNet). Where compiling fails (no C++ compiler, say), it warns and trains eagerly."""
        if self.backbone.compiles:
            self._train_trunk = torch.compile(self.backbone.trunk.forward)

    def __getstate__(self) -> dict:
        """Copies and pickles leave the compiled trunk out: it runs this module's trunk, not theirs."""
        return {**super().__getstate__(), "_train_trunk": None}

    @property
    def name(self) -> str:
        """'DenseNet+MetricHead'-style name of the model."""
        return f"{self.backbone.name}+{self.head.name}"

    @property
    def descriptor_size(self) -> int:
        return self.head.descriptor_size

    def embed(self, patches: torch.Tensor) -> torch.Tensor:
        """(B, C, 64, 64) patches -> (B, descriptor_size) descriptors."""
        return self._embed(patches, self.backbone.trunk)

    def _embed(self, patches: torch.Tensor, trunk: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:
        features = trunk(patches.contiguous(memory_format=torch.channels_last))
        return self.head.embed(self.backbone.last(features))

    def _train_embed(self, patches: torch.Tensor) -> torch.Tensor:
        """`embed` through the compiled trunk, if there is one (`compile_training`)."""
        if self._train_trunk is not None:
            try:
                return self._embed(patches, self._train_trunk)
            except BackendCompilerFailed as error:
                warnings.warn(f"torch.compile failed ({error}); training uncompiled (compile=false hides this)",
                              stacklevel=2)
                self._train_trunk = None
        return self.embed(patches)

    def forward(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """Scores of patch pairs (B, C, 64, 64) x 2 -> (B,)."""
        da, db = self.embed(torch.cat([a, b])).chunk(2)
        return self.head.score(da, db)

    @staticmethod
    def _flatten(batch: Pairs | PlacedPairs) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(B, k, C, H, W) pair stacks from the DataModule to (B*k, C, H, W), labels to (B*k,)."""
        return batch.a.flatten(0, 1), batch.b.flatten(0, 1), batch.labels.flatten()

    def _descriptors(self, batch: Pairs | PlacedPairs, embed: Callable[[torch.Tensor], torch.Tensor] | None = None
                     ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Descriptors of a batch's a and b patches (by `embed`, else `self.embed`) and its labels."""
        a, b, y = self._flatten(batch)
        da, db = (embed or self.embed)(torch.cat([a, b])).chunk(2)
        return da, db, y

    def _step(self, batch: Pairs) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        da, db, y = self._descriptors(batch)
        return self.head.loss(da, db, y), self.head.score(da, db).float(), y

    def training_step(self, batch: Pairs | PlacedPairs, batch_idx: int) -> torch.Tensor:
        """The pairs' loss, with the negatives of a batch of positive pairs alone (`PositivePairs`) drawn from
        the batch, plus the weighted loss of the hard negatives mined among the batch's other places."""
        da, db, y = self._descriptors(batch, self._train_embed)
        placed = isinstance(batch, PlacedPairs)
        if self.mining.weight and not placed:
            raise DataError(f"mining.weight={self.mining.weight}: these training batches carry no places "
                            "(datamodules.batches.PlacedPairs, as datamodules.datasets.TrainPairs gives); set "
                            "mining.weight=0")
        places = [p.flatten(0, 1) for p in (batch.places_a, batch.places_b)] if placed else []
        if isinstance(batch, PositivePairs):
            rows, cols = shuffled_negatives(*places, self.mining.min_distance)
            loss = self.head.loss(torch.cat([da, da[rows]]), torch.cat([db, db[cols]]),
                                  torch.cat([y, y.new_zeros(len(rows))]))
        else:
            loss = self.head.loss(da, db, y)
        self.log("train/pair_loss", loss, batch_size=len(y))
        if self.mining.weight:
            hard = mined_loss(self.head, da, db, *places, y == 1, self.mining)
            self.log("train/hard_loss", hard, batch_size=len(y))
            loss = loss + self.mining.weight * hard
        self.log("train/loss", loss, prog_bar=True, batch_size=len(y))
        return loss

    def on_validation_epoch_start(self) -> None:
        self._figure_batch = None

    def validation_step(self, batch: Pairs, batch_idx: int) -> None:
        loss, scores, y = self._step(batch)
        self.log("val/loss", loss, batch_size=len(y), sync_dist=True)
        self._update((self.val_fpr95, self.val_auc, self.val_roc), scores, y)
        if self._figure_batch is None:
            self._figure_batch = (*self._flatten(batch), scores)

    def on_validation_epoch_end(self) -> None:
        fpr95 = self.val_fpr95.compute()
        if not self.trainer.sanity_checking:
            self.val_fpr95_best.update(fpr95)
        best = fpr95 if self.trainer.sanity_checking else self.val_fpr95_best.compute()
        self.log_dict({"val/fpr95": fpr95, "val/auc": self.val_auc.compute(), "val/fpr95_best": best},
                      prog_bar=True, sync_dist=True)
        fpr, tpr, _ = self.val_roc.compute()
        for metric in (self.val_fpr95, self.val_auc, self.val_roc):
            metric.reset()
        if isinstance(self.logger, TensorBoardLogger) and self.global_rank == 0 and self._figure_batch:
            step = self.global_step
            self.logger.experiment.add_figure(
                "val/roc", roc_figure({"val": (fpr.cpu().numpy(), tpr.cpu().numpy())}, {"val": float(fpr95)}), step)
            self.logger.experiment.add_figure("val/pairs", self.pairs_figure(*self._figure_batch), step)

    def pairs_figure(self, a, b, y, scores):
        """A grid of the first matching and non-matching pairs of a batch with their scores."""
        y, scores = y.cpu().numpy(), scores.float().cpu().numpy()
        n = self.hparams.figure_pairs
        pick = np.r_[np.flatnonzero(y == 1)[: n // 2], np.flatnonzero(y == 0)[: n - n // 2]]
        patch = PatchParams(**(self.hparams.data or {}).get("patch", {}))
        names = channel_names(tuple(self.hparams.channels or CHANNELS), patch)
        return patch_pairs_figure(a[pick].cpu().numpy(), b[pick].cpu().numpy(), y[pick], scores[pick],
                                  channels=names[: a.shape[1]])

    @staticmethod
    def _update(metrics: tuple, scores: torch.Tensor, y: torch.Tensor) -> None:
        """FPR95 on the raw scores; AUROC and ROC on sigmoid(score), a probability (torchmetrics would apply a
        sigmoid only to batches with values outside [0, 1], mixing two scales)."""
        fpr95, auc, roc = metrics
        fpr95.update(scores, y)
        auc.update(scores.sigmoid(), y)
        roc.update(scores.sigmoid(), y)

    def on_test_epoch_start(self) -> None:
        dataset = self.trainer.test_dataloaders.dataset
        if not isinstance(dataset, PairPatches):
            raise DataError(f"test data {type(dataset).__name__}: the test loop describes each patch once and "
                            "needs datamodules.datasets.PairPatches (items: IndexedPatch; with .pairs, .labels)")
        self._test_items, self._test_descriptors = dataset, []

    def test_step(self, batch: IndexedPatch, batch_idx: int) -> None:
        """Describe a batch of the test pairs' patches (`datamodules.datasets.PairPatches`: each patch once);
        the pairs are scored at the epoch's end."""
        self._test_descriptors.append((batch.index, self.embed(batch.patch)))

    def on_test_epoch_end(self) -> None:
        pairs = torch.as_tensor(self._test_items.pairs, device=self.device)
        labels = torch.as_tensor(self._test_items.labels, device=self.device).long()
        items = len(self._test_items)
        index = torch.cat([i for i, _ in self._test_descriptors])
        descriptors = torch.cat([d for _, d in self._test_descriptors]).float()  # scored outside autocast
        self._test_descriptors = []
        if self.trainer.world_size > 1:  # every rank's patches (a DistributedSampler gives each as many)
            index, descriptors = self.all_gather(index).flatten(0, 1), self.all_gather(descriptors).flatten(0, 1)
        table = descriptors.new_zeros(items, descriptors.shape[1])
        described = torch.zeros(items, dtype=torch.bool, device=table.device)
        table[index], described[index] = descriptors, True
        rank, ranks = self.global_rank, self.trainer.world_size  # each rank scores its share of the pairs
        keep = described[pairs].all(1) & (torch.arange(len(pairs), device=pairs.device) % ranks == rank)
        pairs, labels = pairs[keep], labels[keep]  # all pairs, unless limit_test_batches left patches out
        loss = 0.0
        for start in range(0, len(pairs), TEST_SCORE_PAIRS):
            a, b = table[pairs[start:start + TEST_SCORE_PAIRS]].unbind(1)
            y = labels[start:start + TEST_SCORE_PAIRS]
            loss = loss + self.head.loss(a, b, y) * len(y)
            self._update((self.test_fpr95, self.test_auc, self.test_roc), self.head.score(a, b).float(), y)
        self.log("test/loss", loss / max(1, len(pairs)), sync_dist=True)
        self.log_dict({"test/fpr95": self.test_fpr95.compute(), "test/auc": self.test_auc.compute()}, sync_dist=True)
        fpr, tpr, _ = self.test_roc.compute()
        self.test_curve = (fpr.cpu().numpy(), tpr.cpu().numpy())
        for metric in (self.test_fpr95, self.test_auc, self.test_roc):
            metric.reset()

    def configure_optimizers(self):
        if self.hparams.optimizer is None:
            raise DataError("optimizer: no optimizer config given; training needs one (see conf/train.yaml)")
        optimizer = instantiate(self.hparams.optimizer)(params=self.parameters())
        if self.hparams.scheduler is None:
            return optimizer
        scheduler = instantiate(self.hparams.scheduler)(optimizer=optimizer)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}
