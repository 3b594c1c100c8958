from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vpi_sumo.errors import InputError
from vpi_sumo.render.geometry import (
    classify_ground,
    load_geometry,
    offset_polyline,
    point_in_polygon,
    zebra_stripes,
)

NETCONVERT = Path(sys.executable).with_name("netconvert")


def test_team_network_layers(geo) -> None:
    names = {n: len(p) for n, _, p in geo.layers}
    assert names["crossing"] == 4 and names["zebra"] > 20
    assert names["sidewalk"] >= 8 and names["lane"] >= 16 and names["centre_line"] == 8
    assert names["divider"] > 0 and names["curb"] == 8
    assert geo.centre == (0.0, 0.0)
    assert len(geo.buildings) >= 4


def test_buildings_stay_off_roads_and_sidewalks(geo) -> None:
    for b in geo.buildings:
        for corner in np.vstack([b.footprint, b.footprint.mean(axis=0, keepdims=True)]):
            assert not any(point_in_polygon(*corner, p) for p in geo.sidewalk_polys + geo.road_polys)


def test_ground_classes_on_the_south_arm(geo) -> None:
    assert classify_ground(geo, 0.0, -9.5) == "on the crosswalk"
    assert classify_ground(geo, 3.0, -40.0) == "in the roadway"
    assert classify_ground(geo, 7.4, -40.0) == "at the curb"
    assert classify_ground(geo, 9.0, -40.0) == "on the sidewalk"


def test_geometry_is_cached_per_path(geo) -> None:
    assert load_geometry(Path(geo.source)) is geo


def test_missing_and_garbage_networks_are_input_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_geometry(tmp_path / "nope.net.xml")
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge id='x'")
    with pytest.raises(InputError, match="bad.net.xml"):
        load_geometry(bad)


def test_polyline_helpers() -> None:
    line = np.array([[0.0, 0.0], [10.0, 0.0]])
    np.testing.assert_allclose(offset_polyline(line, 2.0), [[0.0, 2.0], [10.0, 2.0]])
    stripes = zebra_stripes(line, 4.0)
    assert len(stripes) == 10  # 0.5 m bars every 1 m over 10 m
    assert all(np.ptp(s[:, 1]) == pytest.approx(3.6) for s in stripes)


@pytest.mark.skipif(not NETCONVERT.exists(), reason="netconvert not installed")
def test_any_network_loads_a_t_junction_with_a_one_way_arm(tmp_path: Path) -> None:
    (tmp_path / "n.nod.xml").write_text(
        '<nodes><node id="C" x="0" y="0" type="priority"/><node id="W" x="-80" y="0"/>'
        '<node id="E" x="80" y="0"/><node id="S" x="0" y="-80"/></nodes>')
    (tmp_path / "e.edg.xml").write_text(
        '<edges><edge id="WC" from="W" to="C" numLanes="1" speed="13" width="3.2"/>'
        '<edge id="CW" from="C" to="W" numLanes="1" speed="13" width="3.2"/>'
        '<edge id="CE" from="C" to="E" numLanes="2" speed="13" width="3.2"/>'
        '<edge id="SC" from="S" to="C" numLanes="1" speed="13"/></edges>')
    out = tmp_path / "t.net.xml"
    subprocess.run([str(NETCONVERT), "-n", str(tmp_path / "n.nod.xml"), "-e", str(tmp_path / "e.edg.xml"),
                    "--sidewalks.guess", "--crossings.guess", "--walkingareas", "--offset.disable-normalization",
                    "-o", str(out)], check=True, capture_output=True)
    g = load_geometry(out)
    names = {n: len(p) for n, _, p in g.layers}
    assert names["lane"] >= 4 and names["sidewalk"] >= 3
    assert names["centre_line"] == 2  # only W<->C has an opposite edge
    assert g.centre == (0.0, 0.0)
