"""Shared fixtures: the real LiDAR samples beside the repository (skipped where absent)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REAL = Path(os.environ.get("ZOO_REAL_DATA", REPO.parent / "shared" / "data" / "real"))


@pytest.fixture(scope="session")
def real_data() -> Path:
    """`../shared/data/real`; tests that need it skip where a checkout has no `shared/` beside it."""
    if not REAL.is_dir():
        pytest.skip(f"real LiDAR samples not found at {REAL} (set ZOO_REAL_DATA to their folder)")
    return REAL
