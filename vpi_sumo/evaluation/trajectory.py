"""Reading an episode's step log back: ``DIR/trajectories/<scenario_id>__<method>.csv`` (columns as
``StepRecord.to_row()``) into ``StepRecord`` objects for the metrics and the figures."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from vpi_sumo.errors import InputError
from vpi_sumo.records import STATE_CSV_COLUMNS, StateVector, StepRecord

REQUIRED_COLUMNS: tuple[str, ...] = (
    *STATE_CSV_COLUMNS, "ego_speed", "mode", "tier", "decel_cmd", "in_junction", "triggered", "path_offset",
    "ped_in_corridor",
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
    n = len(df)

    def floats(name: str) -> list[float]:
        return [float(v) for v in df[name].tolist()]

    def flags(name: str) -> list[bool]:
        return [bool(v) for v in df[name].tolist()]

    def optional(name: str) -> list[float | None]:
        return [_opt(v) for v in df[name].tolist()] if name in df.columns else [None] * n

    # column by column (a row-wise itertuples took most of the report's Figure 6 time); the same conversions
    t, vx, vy, vvx, vvy, px, py, pvx, pvy, dist = (floats(c) for c in STATE_CSV_COLUMNS)
    ego_speed, decel, offset = floats("ego_speed"), floats("decel_cmd"), floats("path_offset")
    modes = [str(v) for v in df["mode"].tolist()]
    tiers = [int(v) for v in df["tier"].tolist()]
    in_junction, triggered, in_corridor = flags("in_junction"), flags("triggered"), flags("ped_in_corridor")
    zone = flags("zone_entry") if "zone_entry" in df.columns else [False] * n
    ttc, odo = optional("ttc"), optional("odometer")
    return [
        StepRecord(t=t[i], state=StateVector(t[i], vx[i], vy[i], vvx[i], vvy[i], px[i], py[i], pvx[i], pvy[i],
                                             dist[i]),
                   ego_speed=ego_speed[i], mode=modes[i], tier=tiers[i], decel_cmd=decel[i], ttc=ttc[i],
                   in_junction=in_junction[i], triggered=triggered[i], path_offset=offset[i],
                   ped_in_corridor=in_corridor[i], odometer=odo[i], zone_entry=zone[i])
        for i in range(n)
    ]
