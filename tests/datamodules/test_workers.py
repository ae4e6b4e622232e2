"""Loader workers at a lower scheduling priority than training (data.worker_nice)."""
import os

import pytest
import torch
from torch.utils.data import Dataset

from datamodules.errors import DataError
from datamodules.workers import check_nice, loader, worker_init


class Niceness(Dataset):
    def __len__(self) -> int:
        return 2

    def __getitem__(self, n: int) -> torch.Tensor:
        return torch.tensor([os.nice(0), torch.initial_seed() % 2**62])


def _worker_values(monkeypatch, seed_workers: str) -> torch.Tensor:
    """Each item's (niceness, torch seed) from one worker process at niceness +5."""
    monkeypatch.setenv("PL_SEED_WORKERS", seed_workers)
    torch.manual_seed(0)  # the loader's base seed
    return torch.cat(list(loader(Niceness(), 1, 5, persistent=False, batch_size=1)))


def test_workers_run_that_much_nicer_and_keep_lightnings_seeding(monkeypatch):
    mine = os.nice(0)
    plain, seeded = _worker_values(monkeypatch, "0"), _worker_values(monkeypatch, "1")
    assert plain[:, 0].tolist() == seeded[:, 0].tolist() == [min(19, mine + 5)] * 2
    assert os.nice(0) == mine  # training's own priority is left as it is
    assert seeded[0, 1] != plain[0, 1]  # seed_everything(workers=True): Lightning's worker seeding still runs
    assert worker_init(0) is None  # the same priority: no init function, Lightning adds its own


def test_loader_keeps_workers_across_epochs_unless_told():
    assert loader(Niceness(), 1, 5).persistent_workers
    assert not loader(Niceness(), 1, 5, persistent=False).persistent_workers  # the one-pass test loader
    assert not loader(Niceness(), 0, 5).persistent_workers  # no workers to keep
    assert loader(Niceness(), 0, 0, batch_size=2).batch_size == 2  # options reach the DataLoader
    assert loader(Niceness(), 0, 0).worker_init_fn is None


def test_bad_niceness_names_the_key():
    for bad in (-1, 20, 2.5, True):
        with pytest.raises(DataError, match=r"data.worker_nice=.*integer from 0"):
            check_nice(bad)
