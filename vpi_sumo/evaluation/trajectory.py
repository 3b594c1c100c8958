"""Reading an episode's step log back: ``DIR/trajectories/<scenario_id>__<method>.csv`` (columns as
``StepRecord.to_row()``) into ``StepRecord`` objects for the metrics and the figures."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from vpi_sumo.errors import InputError
from vpi_sumo.records import StateVector, StepRecord

REQUIRED_COLUMNS: tuple[str, ...] = (
    "time", "veh_x", "veh_y", "veh_vx", "veh_vy", "ped_x", "ped_y", "ped_vx", "ped_vy", "distance",
    "ego_speed", "mode", "tier", "decel_cmd", "in_junction", "triggered", "path_offset", "ped_in_corridor",
)


def trajectory_path(results_dir: Path, scenario_id: str, method: str) -> Path:
    return Path(results_dir) / "trajectories" / f"{scenario_id}__{method}.csv"


def _opt(value: object) -> float | None:
    return None if pd.isna(value) else float(value)  # type: ignore[arg-type]


def read_trajectory(path: Path) -> list[StepRecord]:
    """The StepRecords of one trajectory CSV; a missing file or column is an InputError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: trajectory file not found")
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: unreadable CSV ({exc.__class__.__name__})") from None
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    has_ttc, has_odo, has_zone = "ttc" in df.columns, "odometer" in df.columns, "zone_entry" in df.columns
    steps: list[StepRecord] = []
    for r in df.itertuples(index=False):
        state = StateVector(float(r.time), float(r.veh_x), float(r.veh_y), float(r.veh_vx), float(r.veh_vy),
                            float(r.ped_x), float(r.ped_y), float(r.ped_vx), float(r.ped_vy), float(r.distance))
        steps.append(StepRecord(
            t=float(r.time), state=state, ego_speed=float(r.ego_speed), mode=str(r.mode), tier=int(r.tier),
            decel_cmd=float(r.decel_cmd), ttc=_opt(r.ttc) if has_ttc else None,
            in_junction=bool(r.in_junction), triggered=bool(r.triggered), path_offset=float(r.path_offset),
            ped_in_corridor=bool(r.ped_in_corridor), odometer=_opt(r.odometer) if has_odo else None,
            zone_entry=bool(r.zone_entry) if has_zone else False,
        ))
    return steps
