"""Scenario export for sumo-gui, and the same closed loop over TraCI."""

from __future__ import annotations

import subprocess
from pathlib import Path

from vpi_sumo.experiments.config import load_config
from vpi_sumo.experiments.episode import EpisodeRunner
from vpi_sumo.experiments.export import export_sumocfg, watch
from vpi_sumo.simulation.world import _find_binary

SMOKE = Path(__file__).resolve().parents[2] / "experiments" / "smoke.toml"


def test_exported_sumocfg_runs_in_sumo(tmp_path: Path) -> None:
    config = load_config(SMOKE)
    cfg = export_sumocfg(config, "smoke-10", None, tmp_path)  # occluder, bystanders, background traffic
    assert cfg.exists() and (tmp_path / "smoke-10.rou.xml").exists() and (tmp_path / "smoke-10.add.xml").exists()
    done = subprocess.run([_find_binary("sumo"), "-c", str(cfg), "--end", "20", "--no-step-log"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_traci_closed_loop_matches_libsumo() -> None:
    """`vpi-sumo watch` drives sumo(-gui) over TraCI; with the plain binary the episode equals libsumo's."""
    config = load_config(SMOKE)
    over_traci = watch(config, "smoke-01", "oracle", binary="sumo")
    runner = EpisodeRunner(config)
    try:
        in_process = runner.run(config.scenarios[0], "oracle").row
    finally:
        runner.close()
    for key in ("pred_intent", "min_ttc_s", "traversal_time_s", "collision", "braked", "trigger_time_s"):
        assert over_traci[key] == in_process[key], key
