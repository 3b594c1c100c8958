from __future__ import annotations

from pathlib import Path

import pytest

from vpi_sumo.render.geometry import SceneGeometry, load_geometry

NET = Path(__file__).resolve().parents[2] / "networks" / "town_zebra.net.xml"


@pytest.fixture(scope="session")
def geo() -> SceneGeometry:
    return load_geometry(NET)
