"""Shared fixtures: paths of the checked-in networks and route files."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
NETWORKS = {"signalised": REPO_ROOT / "networks" / "town_signalised.net.xml",
            "zebra": REPO_ROOT / "networks" / "town_zebra.net.xml"}
ROUTES_DIR = REPO_ROOT / "routes"


@pytest.fixture(params=sorted(NETWORKS))
def net_variant(request: pytest.FixtureRequest) -> str:
    """Each network variant name in turn (``signalised``, ``zebra``)."""
    return request.param


@pytest.fixture
def net_file(net_variant: str) -> Path:
    """The checked-in .net.xml of ``net_variant``."""
    return NETWORKS[net_variant]


@pytest.fixture
def routes_dir() -> Path:
    return ROUTES_DIR
