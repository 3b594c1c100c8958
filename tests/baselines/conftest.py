"""Shared fixtures: small synthetic data sets and tiny model configs so the tests train in seconds."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from vpi_sumo.baselines.models import intent_label
from vpi_sumo.baselines.synthetic import SyntheticSample, synthetic_dataset

# architecture shrunk, training shortened; everything else (features, loop, early stopping) as in use
TINY: dict[str, dict[str, Any]] = {
    "svm": {},
    "lstm": {"hidden": 16, "epochs": 40, "patience": 8, "threads": 1},
    "capformer": {"d_model": 32, "heads": 4, "layers": 1, "ff": 64, "head_hidden": 16, "epochs": 40,
                  "patience": 8, "threads": 1},
}


@pytest.fixture(scope="session")
def tiny() -> dict[str, dict[str, Any]]:
    return TINY


@pytest.fixture(scope="session")
def train_set() -> list[SyntheticSample]:
    return synthetic_dataset(48, seed=11)


@pytest.fixture(scope="session")
def test_set() -> list[SyntheticSample]:
    return synthetic_dataset(30, seed=12)


def labels(samples: list[SyntheticSample]) -> np.ndarray:
    return np.array([intent_label(s.intent) for s in samples])


@pytest.fixture(scope="session")
def as_labels():
    return labels
