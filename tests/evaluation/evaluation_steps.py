"""Hand-made step logs for the evaluation tests: the ego drives along +x, the pedestrian stands still."""

from __future__ import annotations

import math
from collections.abc import Sequence

from vpi_sumo.records import StateVector, StepRecord

DT = 0.05


def drive(speeds: Sequence[float], ped: tuple[float, float], *, corridor_halfwidth: float = 1.75,
          trigger_at: int | None = None, zone_at: int | None = None, decel: Sequence[float] | None = None,
          with_odometer: bool = True, t0: float = 0.0) -> list[StepRecord]:
    """One StepRecord per speed; position advances by the previous step's speed × DT (Euler, like SUMO)."""
    steps: list[StepRecord] = []
    x = 0.0
    for i, v in enumerate(speeds):
        if i > 0:
            x += speeds[i - 1] * DT
        px, py = ped
        d = math.hypot(px - x, py)
        a = 0.0 if decel is None else decel[i]
        state = StateVector(t0 + i * DT, x, 0.0, v, 0.0, px, py, 0.0, 0.0, d)
        steps.append(StepRecord(
            t=t0 + i * DT, state=state, ego_speed=v, mode="EMERGENCY" if a > 0 else "AUTOPILOT",
            tier=4 if a > 0 else 0, decel_cmd=a, ttc=None, in_junction=True, triggered=(i == trigger_at),
            path_offset=abs(py), ped_in_corridor=abs(py) <= corridor_halfwidth and px > x,
            odometer=x if with_odometer else None, zone_entry=(i == zone_at),
        ))
    return steps
