"""Synthetic labelled trajectory buffers for tests and for the benchmark without SUMO.

A straight approach to a crossing: the ego drives at a constant speed (with a little jitter) toward a
crosswalk; a pedestrian waits at the curb beside it. A non-yielding pedestrian steps off and walks toward
the ego's path; a yielding one stays at the curb (standing, or strolling along the sidewalk). The buffer
runs from the start until the bumper-to-pedestrian distance falls below the 15 m trigger radius (Eq. 2),
sampled at 20 Hz, with pedestrian velocity by finite difference of noisy positions as in the simulator.
Each scenario is placed in the world with a random rotation and offset, and on a random side of the road.

``hard_fraction`` of the scenarios get the mixed signals of the paper's moderate ambiguity: a non-yielding
pedestrian that hesitates before going, a yielding one that makes a false start and steps back.
These are not Dataset 1; they only make the models' job possible to check and the timings realistic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vpi_sumo.records import AGE_GROUPS, AgeGroup, Ambiguity, Intent, StateVector, TrajectoryBuffer

DT = 0.05
TRIGGER_RADIUS = 15.0


@dataclass(frozen=True)
class SyntheticSample:
    scenario_id: str
    intent: Intent
    age_group: AgeGroup
    ambiguity: Ambiguity
    buffer: TrajectoryBuffer | None


def _rotate(x: np.ndarray, y: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(theta), math.sin(theta)
    return c * x - s * y, s * x + c * y


def synthetic_buffer(rng: np.random.Generator, intent: Intent, hard: bool = False,
                     start_range: tuple[float, float] = (25.0, 60.0), position_noise: float = 0.005,
                     max_steps: int = 600) -> TrajectoryBuffer:
    """One buffer (see the module docstring); the world placement is drawn from ``rng``."""
    ego_speed = rng.uniform(6.5, 9.5)
    crossing = rng.uniform(*start_range)  # distance from the ego's start to the crosswalk (ego frame +x)
    side = rng.choice([-1.0, 1.0])
    ped0 = np.array([crossing + rng.uniform(-1.0, 1.0), side * rng.uniform(2.5, 4.5)])
    walk_speed = rng.uniform(0.9, 2.0)
    # the pedestrian acts 1-4 s before the ego would reach the trigger radius, as at a real crossing
    arrival = max(0.0, (crossing - TRIGGER_RADIUS) / ego_speed)
    start_delay = max(0.0, arrival - rng.uniform(1.0, 4.0))
    cross_length = abs(ped0[1]) + rng.uniform(2.0, 5.0)  # to the far side of the ego's lane, then stands
    stroll = rng.random() < 0.4  # yielding pedestrians who walk along the sidewalk instead of standing
    stroll_speed = rng.uniform(0.4, 1.3) * rng.choice([-1.0, 1.0])

    t = np.arange(max_steps) * DT
    vx_ped = np.zeros(max_steps)
    vy_ped = np.zeros(max_steps)
    if intent == "non_yielding":
        going = t >= start_delay
        if hard:  # hesitation: stops for a while after the first steps, then goes
            pause = (t >= start_delay + 0.5) & (t < start_delay + 0.5 + rng.uniform(0.8, 1.6))
            going &= ~pause
        walked = np.cumsum(going) * DT * walk_speed
        vy_ped[going & (walked <= cross_length)] = -side * walk_speed
    else:
        if stroll:
            vx_ped[:] = stroll_speed
        if hard:  # false start: a few steps toward the road, then back to the curb
            out = (t >= start_delay) & (t < start_delay + 0.6)
            back = (t >= start_delay + 0.6) & (t < start_delay + 1.2)
            vy_ped[out] = -side * walk_speed * 0.7
            vy_ped[back] = side * walk_speed * 0.7
    ped_x = ped0[0] + np.concatenate([[0.0], np.cumsum(vx_ped[:-1] * DT)])
    ped_y = ped0[1] + np.concatenate([[0.0], np.cumsum(vy_ped[:-1] * DT)])
    speed = np.clip(ego_speed + rng.normal(0.0, 0.05, max_steps).cumsum() * 0.1, 0.5, None)
    veh_x = np.concatenate([[0.0], np.cumsum(speed[:-1] * DT)])
    veh_y = np.zeros(max_steps)

    # world placement: rotate by theta, shift by an offset; observed positions carry sensor-like noise
    theta = rng.uniform(0.0, 2.0 * math.pi)
    offset = rng.uniform(-300.0, 300.0, size=2)
    wx_v, wy_v = _rotate(veh_x, veh_y, theta)
    wx_p, wy_p = _rotate(ped_x, ped_y, theta)
    wx_v, wy_v = wx_v + offset[0], wy_v + offset[1]
    wx_p = wx_p + offset[0] + rng.normal(0.0, position_noise, max_steps)
    wy_p = wy_p + offset[1] + rng.normal(0.0, position_noise, max_steps)
    wvx_v, wvy_v = _rotate(speed, np.zeros(max_steps), theta)
    pvx = np.concatenate([[0.0], np.diff(wx_p) / DT])
    pvy = np.concatenate([[0.0], np.diff(wy_p) / DT])
    dist = np.hypot(wx_p - wx_v, wy_p - wy_v)

    end = int(np.argmax(dist < TRIGGER_RADIUS)) if (dist < TRIGGER_RADIUS).any() else max_steps - 1
    states = tuple(
        StateVector(float(t[i]), float(wx_v[i]), float(wy_v[i]), float(wvx_v[i]), float(wvy_v[i]),
                    float(wx_p[i]), float(wy_p[i]), float(pvx[i]), float(pvy[i]), float(dist[i]))
        for i in range(end + 1)
    )
    return TrajectoryBuffer(dt=DT, states=states)


def synthetic_dataset(n: int, seed: int, hard_fraction: float = 0.0,
                      start_range: tuple[float, float] = (25.0, 60.0)) -> list[SyntheticSample]:
    """``n`` samples, intents alternating, age groups cycling, ``hard_fraction`` of them 'moderate'."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        intent: Intent = "non_yielding" if i % 2 else "yielding"
        hard = bool(rng.random() < hard_fraction)
        buffer = synthetic_buffer(rng, intent, hard=hard, start_range=start_range)
        out.append(SyntheticSample(f"synthetic-{i:03d}", intent, AGE_GROUPS[(i // 2) % 3],
                                   "moderate" if hard else "clear", buffer))
    return out
