"""Scenario export for sumo-gui: a .sumocfg with the scenario's actors, and a live closed-loop viewer.

SUMO cannot replay the project's scripted pedestrian from files (hesitation, false starts and reversals are
driven through libsumo), so the exported .sumocfg gives an approximate, native-SUMO version of the scenario (the
ego on its route at its speed, the target pedestrian walking its crosswalk, bystanders, background traffic, the
parked occluder as a polygon), and `vpi-sumo watch` runs the exact closed loop in sumo-gui over TraCI.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

from vpi_sumo.errors import InputError
from vpi_sumo.experiments.config import ExperimentConfig
from vpi_sumo.records import heading_to_unit
from vpi_sumo.simulation.network import load_layout
from vpi_sumo.simulation.scenario import Scenario
from vpi_sumo.simulation.sumocfg import write_sumocfg
from vpi_sumo.simulation.world import EGO_LANE, ROUTE_FILES, EpisodeWorld, SumoSession


def find_scenario(config: ExperimentConfig, scenario_id: str) -> Scenario:
    for sc in config.scenarios:
        if sc.id == scenario_id:
            return sc
    raise InputError(f"--scenario: no scenario '{scenario_id}' in the config")


def export_sumocfg(config: ExperimentConfig, scenario_id: str, method: str | None, out_dir: Path) -> Path:
    sc = find_scenario(config, scenario_id)
    layout = load_layout(config.network)
    session = SumoSession()
    try:  # build the scenario once to get its geometry (paths, the occluder)
        world = EpisodeWorld(session, layout, sc, net_file=config.network, step_length=config.step_length,
                             sumo_seed=sc.seed % 2**31,
                             corridor_half_width=config.perception["corridor_half_width_m"],
                             native_yielding=bool(config.simulation["native_yielding"]))
        g = world.geometry
    finally:
        session.close()
    out_dir.mkdir(parents=True, exist_ok=True)
    edges = " ".join(g.ego_edges)
    far = g.walk_path.points[-1]
    start = g.walk_path.points[0]
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f"<!-- scenario {sc.id}: approximate native-SUMO version (see vpi_sumo/experiments/export.py) -->",
        "<routes>",
        f'    <vehicle id="ego" type="ego" depart="0" departLane="{EGO_LANE[sc.ego_route]}" '
        f'departPos="{max(0.0, g.ego_start_s):.2f}" departSpeed="{sc.ego_speed_mps:.3f}" '
        f'maxSpeed="{sc.ego_speed_mps:.3f}">',
        f'        <route edges="{edges}"/>',
        "    </vehicle>",
        '    <person id="ped_target" depart="0" departPos="random">',
        f'        <walk from={quoteattr(_nearest_edge(layout, start))} to={quoteattr(_nearest_edge(layout, far))} '
        f'speed="{sc.ped_speed_mps:.2f}"/>',
        "    </person>",
        "</routes>",
    ]
    routes = out_dir / f"{sc.id}.rou.xml"
    routes.write_text("\n".join(lines) + "\n")
    additional: list[Path] = []
    if g.occluder is not None:
        o = g.occluder
        ux, uy = heading_to_unit(o.heading_deg)
        lx, ly = -uy, ux
        corners = [(o.x + lx * s * o.width / 2 - ux * f * o.length, o.y + ly * s * o.width / 2 - uy * f * o.length)
                   for s, f in ((1, 0), (-1, 0), (-1, 1), (1, 1))]
        shape = " ".join(f"{x:.2f},{y:.2f}" for x, y in corners)
        add = out_dir / f"{sc.id}.add.xml"
        add.write_text(f'<additional>\n    <poly id="parked_occluder" color="60,60,150" fill="1" layer="5" '
                       f'shape="{shape}"/>\n</additional>\n')
        additional.append(add)
    route_files = [ROUTE_FILES["ego"], routes] + ([ROUTE_FILES["background"]] if sc.background_traffic else [])
    route_files += [ROUTE_FILES["bystanders"]] if sc.bystanders else []
    return write_sumocfg(out_dir / f"{sc.id}.sumocfg", config.network, route_files, additional,
                         step_length=config.step_length, seed=sc.seed % 2**31)


def _nearest_edge(layout, xy) -> str:  # noqa: ANN001
    import sumolib  # noqa: PLC0415

    net = sumolib.net.readNet(str(layout.net_file), withPedestrianConnections=True)
    lanes = net.getNeighboringLanes(xy[0], xy[1], 6.0)
    sidewalks = [(d, lane) for lane, d in lanes if lane.allows("pedestrian") and not lane.getEdge().isSpecial()]
    if not sidewalks:
        raise InputError(f"no sidewalk near ({xy[0]:.1f}, {xy[1]:.1f}) for the exported pedestrian")
    return min(sidewalks, key=lambda t: t[0])[1].getEdge().getID()


def watch(config: ExperimentConfig, scenario_id: str, method: str | None, binary: str = "sumo-gui") -> dict:
    """Run one closed-loop episode in sumo-gui over TraCI (needs a display)."""
    import traci  # noqa: PLC0415

    from vpi_sumo.experiments.episode import EpisodeRunner  # noqa: PLC0415

    sc = find_scenario(config, scenario_id)
    runner = EpisodeRunner(config, session=SumoSession(traci, binary=binary))
    try:
        return runner.run(sc, method or config.methods[0].name).row
    finally:
        runner.close()
