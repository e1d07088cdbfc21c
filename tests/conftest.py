"""Shared fixtures: the read-only data beside the checkout, and small trained maps."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
ROBOTASKS9 = SHARED / "data" / "robottasks9"

if (SHARED / "menagerie").is_dir():
    os.environ.setdefault("MENAGERIE_ROOT", str(SHARED / "menagerie"))


@pytest.fixture(scope="session")
def robottasks9() -> Path:
    if not ROBOTASKS9.is_dir():
        pytest.skip("../shared/data/robottasks9 is not beside this checkout")
    return ROBOTASKS9


@pytest.fixture(scope="session")
def synthetic_splits():
    """Tuples of a known state-conditioned linear map (about 3000 train tuples)."""
    from models.data import prepare_tuples
    from models.synthetic import linear_map_demonstrations

    return prepare_tuples(linear_map_demonstrations(16, 210, seed=0))


@pytest.fixture(scope="session")
def quick_members(synthetic_splits):
    """One briefly trained member per variant: {variant: TrainedMember}."""
    from models import known_variants
    from models.training import TrainConfig, train_ensemble

    return {v: train_ensemble(v, [synthetic_splits], [0], TrainConfig(epochs=2), progress=False)[0]
            for v in known_variants()}
