"""The state vector s_t (paper Sec. 3.1) and the trajectory buffer, from raw positions.

Pedestrian velocity is the backward finite difference v_ped = (p_t - p_{t-1}) / dt (the first step has zero
velocity). The vehicle velocity is its speed along its heading. d_t = || b_t - p_ped_t || with b_t SUMO's
vehicle position, which is the front bumper.
"""

from __future__ import annotations

import math

from vpi_sumo.records import StateVector, TrajectoryBuffer, heading_to_unit


class StateEstimator:
    """Builds s_t step by step and keeps every state since t0 (the trajectory buffer)."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.states: list[StateVector] = []
        self._prev_ped: tuple[float, float] | None = None

    def update(self, t: float, veh_xy: tuple[float, float], veh_speed: float, veh_heading_deg: float,
               ped_xy: tuple[float, float]) -> StateVector:
        ux, uy = heading_to_unit(veh_heading_deg)
        if self._prev_ped is None:
            pvx = pvy = 0.0
        else:
            pvx = (ped_xy[0] - self._prev_ped[0]) / self.dt
            pvy = (ped_xy[1] - self._prev_ped[1]) / self.dt
        self._prev_ped = ped_xy
        d = math.hypot(veh_xy[0] - ped_xy[0], veh_xy[1] - ped_xy[1])
        s = StateVector(t, veh_xy[0], veh_xy[1], veh_speed * ux, veh_speed * uy, ped_xy[0], ped_xy[1],
                        pvx, pvy, d)
        self.states.append(s)
        return s

    def buffer(self) -> TrajectoryBuffer:
        """The buffer from t0 up to now, temporally ordered (what the reasoner receives at the trigger)."""
        return TrajectoryBuffer(self.dt, tuple(self.states))


def speed_toward(state: StateVector) -> float:
    """<v_ped, unit(b - p)>: pedestrian speed toward the vehicle's bumper (m/s)."""
    dx, dy = state.veh_x - state.ped_x, state.veh_y - state.ped_y
    n = math.hypot(dx, dy)
    if n < 1e-9:
        return 0.0
    return (state.ped_vx * dx + state.ped_vy * dy) / n
