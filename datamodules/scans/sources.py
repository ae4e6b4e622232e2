"""Building the scan sequences of a data config's split (`data.sequences.<split>`)."""
from __future__ import annotations

from hydra.utils import instantiate
from omegaconf import DictConfig

from datamodules.errors import DataError
from datamodules.scans.sequence import ScanSequence

SPLITS = ("train", "val", "test")


def build_sequences(data: DictConfig, split: str, **overrides) -> list[ScanSequence]:
    """The sequences of `split`: the source called once per entry of `data.sequences[split]`, passed as
    the source's `data.sequence_arg`."""
    if split not in SPLITS:
        raise DataError(f"split {split!r}: use one of {', '.join(SPLITS)}")
    factory = instantiate(data.source, **overrides)
    return [factory(**{data.sequence_arg: entry}) for entry in data.sequences.get(split) or []]
