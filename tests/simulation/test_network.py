"""The town networks, their layout, the route files and the SUMO run options."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from pathlib import Path

import libsumo
import pytest

from vpi_sumo.cli import main
from vpi_sumo.errors import InputError
from vpi_sumo.simulation import network
from vpi_sumo.simulation.network import (
    ARMS,
    CORNERS,
    NETWORK_VARIANTS,
    arm_of_bearing,
    build_all,
    build_network,
    corner_of_point,
    ego_route_edges,
    is_internal_lane,
    load_layout,
    net_files_equal,
    point_in_polygon,
    polyline_midpoint,
    resolve_network,
)
from vpi_sumo.simulation.sumocfg import sumo_args, write_sumocfg

TRIGGER_RADIUS = 15.0  # Eq. 2


@contextmanager
def sumo(args: list[str]):
    libsumo.start(args)
    try:
        yield
    finally:
        libsumo.close()


def route_files(routes_dir: Path, *names: str) -> list[Path]:
    return [routes_dir / f"{name}.rou.xml" for name in names]


# ----------------------------------------------------------------------------------------------------------
# Building
# ----------------------------------------------------------------------------------------------------------


def test_rebuild_equals_checked_in_files(tmp_path: Path) -> None:
    built = build_all(tmp_path)
    assert [p.name for p in built] == [NETWORK_VARIANTS[v].name for v in NETWORK_VARIANTS]
    for path in built:
        assert net_files_equal(path, network.NETWORK_DIR / path.name), path.name
    assert set(tmp_path.iterdir()) == set(built)  # no temporary files left behind
    assert main(["network", "build", "--check"]) == 0


def test_check_reports_a_changed_network(tmp_path: Path) -> None:
    for path in NETWORK_VARIANTS.values():
        shutil.copy(path, tmp_path / path.name)
    zebra = tmp_path / NETWORK_VARIANTS["zebra"].name
    text = zebra.read_text(encoding="utf-8")
    # a different header comment and format version are not a difference ...
    relabelled = re.sub(r"<!--.*?-->", "<!-- generated on another day -->", text, count=1, flags=re.S)
    relabelled = relabelled.replace('<net version="', '<net version="9', 1)
    zebra.write_text(relabelled, encoding="utf-8")
    assert net_files_equal(zebra, NETWORK_VARIANTS["zebra"])
    assert main(["network", "build", "--check", "--out", str(tmp_path)]) == 0
    # ... a different lane width is
    zebra.write_text(relabelled.replace('width="3.50"', 'width="3.60"', 1), encoding="utf-8")
    assert not net_files_equal(zebra, NETWORK_VARIANTS["zebra"])
    assert network.check_networks(tmp_path) == [zebra.name]
    assert main(["network", "build", "--check", "--out", str(tmp_path)]) == 1


def test_build_rejects_unknown_variant(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="variant 'roundabout'"):
        build_network("roundabout", tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_netconvert_is_the_wheels() -> None:
    out = subprocess.run([network.netconvert_path(), "--version"], capture_output=True, text=True,
                         env=network._sumo_env(), check=True).stdout
    assert "netconvert" in out


# ----------------------------------------------------------------------------------------------------------
# Layout
# ----------------------------------------------------------------------------------------------------------


def test_layout_ids_and_widths(net_variant: str, net_file: Path) -> None:
    layout = load_layout(net_file)
    assert load_layout(net_variant) is layout  # cached, and a variant name resolves to the same file
    assert layout.junction_id == "C" and layout.centre == (0.0, 0.0)
    assert layout.approach_edge == {a: f"{a}2C" for a in ARMS}
    assert layout.exit_edge == {a: f"C2{a}" for a in ARMS}
    assert layout.crossing_id == {"N": ":C_c0", "E": ":C_c1", "S": ":C_c2", "W": ":C_c3"}
    assert layout.corner_walkingarea == {"NW": ":C_w0", "NE": ":C_w1", "SE": ":C_w2", "SW": ":C_w3"}
    assert layout.sidewalk_edge["S"] == {"E": "S2C", "W": "C2S"}
    assert layout.sidewalk_lane["E"] == {"N": "E2C_0", "S": "C2E_0"}
    assert layout.lane_width == pytest.approx(3.5)
    assert layout.sidewalk_width == pytest.approx(3.0)
    assert layout.crossing_width == pytest.approx(4.0)
    assert layout.speed_limit == pytest.approx(40 / 3.6, abs=0.01)
    # each crossing spans the four vehicle lanes of its arm, across the arm's axis
    for arm, shape in layout.crossing_shape.items():
        (x0, y0), (x1, y1) = shape[0], shape[-1]
        along_x = arm in ("N", "S")
        assert math.dist(shape[0], shape[-1]) == pytest.approx(4 * 3.5)
        assert (abs(y1 - y0) if along_x else abs(x1 - x0)) < 1e-6
        mx, my = layout.crossing_middle[arm]
        assert layout.in_junction(mx, my)
        assert arm_of_bearing(network.bearing(mx, my)) == arm


def test_lanes_and_sidewalks_in_libsumo(net_file: Path, routes_dir: Path) -> None:
    layout = load_layout(net_file)
    with sumo(sumo_args(net_file, [], end=1)):
        edges = set(libsumo.edge.getIDList())
        assert {*layout.approach_edge.values(), *layout.exit_edge.values(), *layout.crossing_id.values(),
                *layout.corner_walkingarea.values()} <= edges
        for arm in ARMS:
            for edge in (layout.approach_edge[arm], layout.exit_edge[arm]):
                assert libsumo.edge.getLaneNumber(edge) == 3
                assert libsumo.lane.getAllowed(f"{edge}_0") == ("pedestrian",)
                assert libsumo.lane.getWidth(f"{edge}_0") == pytest.approx(3.0)
                for index in (1, 2):
                    assert libsumo.lane.getWidth(f"{edge}_{index}") == pytest.approx(3.5)
                    assert libsumo.lane.getMaxSpeed(f"{edge}_{index}") == pytest.approx(11.11)
                    assert libsumo.lane.getLength(f"{edge}_{index}") > 135.0
        for arm in ARMS:
            assert libsumo.lane.getWidth(layout.crossing_lane[arm]) == pytest.approx(4.0)
        libsumo.simulationStep()


def _pedestrian_crossing_states(net_file: Path) -> dict[str, tuple[str, str | None]]:
    """Link state and controlling traffic light of each walking area -> crossing connection."""
    states = {}
    for conn in ET.parse(net_file).getroot().iter("connection"):
        if conn.get("from", "").startswith(":C_w") and conn.get("to", "").startswith(":C_c"):
            states[conn.get("to")] = (conn.get("state"), conn.get("tl"))
    return states


def test_crossing_types_per_variant(net_variant: str, net_file: Path) -> None:
    layout = load_layout(net_file)
    states = _pedestrian_crossing_states(net_file)
    assert sorted(states) == sorted(layout.crossing_id.values())
    if net_variant == "signalised":
        assert layout.junction_type == "traffic_light" and layout.tls_id == "C" and layout.signalised
        assert all(tl == "C" for _, tl in states.values())
        assert sorted(layout.crossing_link_index.values()) == [16, 17, 18, 19]
        with sumo(sumo_args(net_file, [], end=1)):
            links = libsumo.trafficlight.getControlledLinks("C")
            for arm, index in layout.crossing_link_index.items():
                assert links[index][0][1] == layout.crossing_lane[arm]
            # phase 0 (N-S green) lets pedestrians walk over the E and W arms, not over N and S
            state = libsumo.trafficlight.getRedYellowGreenState("C")
            assert state[layout.crossing_link_index["E"]] == "G" == state[layout.crossing_link_index["W"]]
            assert state[layout.crossing_link_index["N"]] == "r" == state[layout.crossing_link_index["S"]]
    else:
        assert layout.junction_type == "priority" and layout.tls_id is None and not layout.signalised
        assert layout.crossing_link_index == {}
        assert all(state == "M" and tl is None for state, tl in states.values())  # zebra: pedestrians first
        assert all(layout.crossing_priority.values())
        # and every car link through the junction is minor (it must give way on the zebra)
        root = ET.parse(net_file).getroot()
        car_states = {c.get("state") for c in root.iter("connection")
                      if c.get("from") in layout.approach_edge.values() and c.get("via")}
        assert car_states == {"m"}


def test_loader_accepts_a_moved_network_and_rejects_one_without_crossings(tmp_path: Path) -> None:
    """A user network: same sources shifted by (100, 50); and one built without the crossings file."""
    src = network.NETWORK_SRC_DIR
    base = [network.netconvert_path(), "--node-files", str(src / "town_zebra.nod.xml"),
            "--edge-files", str(src / "town.edg.xml"), *network.NETCONVERT_OPTIONS]
    moved = tmp_path / "moved.net.xml"
    subprocess.run([*base, "--connection-files", str(src / "town_zebra.con.xml"), "--offset.x", "100",
                    "--offset.y", "50", "--output-file", str(moved)],
                   check=True, capture_output=True, env=network._sumo_env())
    layout = load_layout(moved)
    assert layout.centre == pytest.approx((100.0, 50.0))
    assert layout.crossing_middle["N"] == pytest.approx((100.0, 59.5))
    assert set(layout.corner_walkingarea) == set(CORNERS)
    bare = tmp_path / "bare.net.xml"
    subprocess.run([*base, "--output-file", str(bare)], check=True, capture_output=True, env=network._sumo_env())
    with pytest.raises(InputError, match="no crossing over arm"):
        load_layout(bare)


def test_bad_network_inputs(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="nowhere.net.xml"):
        resolve_network(str(tmp_path / "nowhere.net.xml"))
    broken = tmp_path / "broken.net.xml"
    broken.write_text("<net><edge id='a'", encoding="utf-8")
    with pytest.raises(InputError, match="broken.net.xml"):
        load_layout(broken)
    assert resolve_network("zebra") == NETWORK_VARIANTS["zebra"].resolve()


# ----------------------------------------------------------------------------------------------------------
# Pure helpers
# ----------------------------------------------------------------------------------------------------------


def test_pure_geometry_helpers() -> None:
    square = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
    assert point_in_polygon(0.0, 0.0, square) and point_in_polygon(0.9, -0.9, square)
    assert not point_in_polygon(1.1, 0.0, square) and not point_in_polygon(0.0, -3.0, square)
    assert polyline_midpoint([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]) == pytest.approx((2.0, 0.0))
    assert polyline_midpoint([(0.0, 0.0), (0.0, 10.0)]) == pytest.approx((0.0, 5.0))
    assert [arm_of_bearing(h) for h in (0, 44, 46, 135.5, 181, 300, 359)] == list("NNESSWN")
    assert [corner_of_point(*p) for p in ((1, 1), (1, -1), (-1, -1), (-1, 1))] == list(CORNERS)
    assert is_internal_lane(":C_9_0") and is_internal_lane(":C_c0_0") and not is_internal_lane("S2C_1")


def test_ego_routes(net_file: Path) -> None:
    layout = load_layout(net_file)
    expected = {"straight": ["S2C", "C2N"], "left": ["S2C", "C2W"], "right": ["S2C", "C2E"]}
    for turn, edges in expected.items():
        assert ego_route_edges(turn) == edges == ego_route_edges(turn, layout)
    assert layout.ego_route("left", from_arm="E") == ["E2C", "C2S"]
    assert layout.ego_route("right", from_arm="W") == ["W2C", "C2S"]
    with pytest.raises(InputError, match="turn 'u-turn'"):
        ego_route_edges("u-turn")


# ----------------------------------------------------------------------------------------------------------
# Trigger geometry (Eq. 2): the ego can be in the junction within 15 m of the exit crosswalk
# ----------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("lane_index", [1, 2])
def test_ego_in_junction_within_trigger_radius_of_exit_crosswalk(net_file: Path, routes_dir: Path,
                                                                  lane_index: int) -> None:
    layout = load_layout(net_file)
    exit_mid = layout.crossing_middle["N"]
    samples = []  # (in junction by lane, in junction by polygon, bumper distance to the exit crosswalk middle)
    with sumo(sumo_args(net_file, route_files(routes_dir, "ego"), end=60)):
        libsumo.vehicle.add("ego", "ego_straight", typeID="ego", departPos="90", departLane=str(lane_index),
                            departSpeed="8")
        libsumo.vehicle.setLaneChangeMode("ego", 0)  # stay in the lane under test
        while "ego" in libsumo.vehicle.getIDList() or libsumo.simulation.getMinExpectedNumber() > 0:
            libsumo.simulationStep()
            if "ego" not in libsumo.vehicle.getIDList():
                continue
            x, y = libsumo.vehicle.getPosition("ego")  # the front bumper
            lane = libsumo.vehicle.getLaneID("ego")
            samples.append((is_internal_lane(lane), layout.in_junction(x, y), math.dist((x, y), exit_mid), y,
                            lane))
            if libsumo.vehicle.getRoadID("ego") == "C2N" and y > 30:
                break
    geometry = network.trigger_geometry(layout, TRIGGER_RADIUS)  # the documented figures (docs/network.md)
    assert geometry["junction_depth"] == pytest.approx(23.0)
    assert geometry["exit_crosswalk_from_entry"] == pytest.approx(21.0)
    assert geometry["in_junction_within_radius"] == pytest.approx(17.0)
    in_junction = [s for s in samples if s[0]]
    assert in_junction, "the ego never drove on an internal lane"
    assert {s[4] for s in in_junction} == {f":C_9_{lane_index - 1}"}  # the straight internal lane, no detour
    # entering, the bumper is still farther than 15 m from the exit crosswalk ...
    assert in_junction[0][2] > TRIGGER_RADIUS
    # ... and inside the junction it comes within the trigger radius: Eq. 2 can fire
    close = [s for s in in_junction if s[2] < TRIGGER_RADIUS]
    assert len(close) >= 10
    # the lane rule and the polygon rule agree (except, possibly, exactly on the polygon's border)
    for by_lane, by_polygon, _, y, _ in samples:
        if abs(abs(y) - 11.5) > 0.05:
            assert by_lane == by_polygon, y


# ----------------------------------------------------------------------------------------------------------
# Routes and run options
# ----------------------------------------------------------------------------------------------------------


def test_route_files_load_and_run(net_file: Path, routes_dir: Path) -> None:
    files = route_files(routes_dir, "ego", "background", "bystanders")
    departed_people, departed_cars = set(), set()
    with sumo(sumo_args(net_file, files, end=120, seed=3)):
        for turn, edges in {"straight": ["S2C", "C2N"], "left": ["S2C", "C2W"], "right": ["S2C", "C2E"]}.items():
            assert list(libsumo.route.getEdges(f"ego_{turn}")) == edges
        assert libsumo.vehicletype.getLength("ego") == pytest.approx(4.6)
        assert libsumo.vehicletype.getWidth("ego") == pytest.approx(1.9)
        assert libsumo.vehicletype.getSpeedDeviation("ego") == 0.0
        libsumo.vehicle.add("ego", "ego_straight", typeID="ego", departLane="best")
        ego_arrived = False
        for _ in range(2400):  # 120 s
            libsumo.simulationStep()
            departed_people.update(libsumo.simulation.getDepartedPersonIDList())
            departed_cars.update(libsumo.simulation.getDepartedIDList())
            ego_arrived |= "ego" in libsumo.simulation.getArrivedIDList()
        assert libsumo.simulation.getCollidingVehiclesNumber() == 0
    assert ego_arrived
    assert {p.split(".")[0] for p in departed_people} == {"by_cross_W", "by_corner_NW", "by_cross_E"}
    assert {c.split(".")[0] for c in departed_cars} >= {"ego", "bg_E_W", "bg_W_E", "bg_N_S"}


def test_sumo_args_start_libsumo(net_file: Path, routes_dir: Path) -> None:
    args = sumo_args(net_file, route_files(routes_dir, "ego"), seed=7, end=30, extra={"time-to-teleport": "-1"})
    assert args[0] == "sumo"
    with sumo(args):
        assert libsumo.simulation.getDeltaT() == pytest.approx(0.05)
        assert libsumo.simulation.getOption("step-method.ballistic") == "true"
        assert libsumo.simulation.getOption("collision.check-junctions") == "true"
        assert libsumo.simulation.getOption("pedestrian.model") == "striping"
        assert float(libsumo.simulation.getOption("pedestrian.striping.dawdling")) == 0.0
        assert libsumo.simulation.getOption("seed") == "7"
        assert float(libsumo.simulation.getOption("time-to-teleport")) == -1.0
        for _ in range(20):
            libsumo.simulationStep()
        assert libsumo.simulation.getTime() == pytest.approx(1.0)


def test_write_sumocfg_runs_with_relative_paths(tmp_path: Path, routes_dir: Path) -> None:
    run_dir = tmp_path / "run"
    local_net = tmp_path / "nets" / "town.net.xml"
    local_net.parent.mkdir()
    shutil.copy(NETWORK_VARIANTS["zebra"], local_net)
    cfg = write_sumocfg(run_dir / "episode.sumocfg", local_net, route_files(routes_dir, "ego"), seed=5, end=10,
                        no_warnings=True)
    root = ET.parse(cfg).getroot()
    assert root.find("input/net-file").get("value") == "../nets/town.net.xml"
    assert root.find("report/no-warnings").get("value") == "true"
    with sumo(["sumo", "-c", str(cfg)]):
        assert libsumo.simulation.getDeltaT() == pytest.approx(0.05)
        assert libsumo.simulation.getOption("seed") == "5"
        assert libsumo.simulation.getOption("collision.check-junctions") == "true"
        libsumo.simulationStep()
    assert [p.name for p in run_dir.iterdir()] == ["episode.sumocfg"]


def test_run_options_reject_bad_input(tmp_path: Path, net_file: Path, routes_dir: Path) -> None:
    missing = tmp_path / "missing.rou.xml"
    with pytest.raises(InputError, match="missing.rou.xml"):
        sumo_args(net_file, [missing])
    with pytest.raises(InputError, match="missing.rou.xml"):
        write_sumocfg(tmp_path / "a.sumocfg", net_file, [missing])
    with pytest.raises(InputError, match="no.net.xml"):
        write_sumocfg(tmp_path / "a.sumocfg", tmp_path / "no.net.xml", [])
    with pytest.raises(InputError, match="extra.rm -rf"):
        sumo_args(net_file, [], extra={"rm -rf": "x"})
    with pytest.raises(InputError, match="step_length"):
        sumo_args(net_file, [], step_length=0)
    with pytest.raises(InputError, match="seed"):
        write_sumocfg(tmp_path / "a.sumocfg", net_file, [], seed=-1)
    assert list(tmp_path.iterdir()) == []
