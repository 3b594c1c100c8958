"""The rule of the paper's rule-based baseline (Table 3), one pure function shared by the rule-based
reasoner and the rule-based braking controller.

    non-yielding  ⇔  d_t < 9.35 m  ∧  speed toward the vehicle > 0.8 m/s

The distance is fixed (no α): the baseline knows nothing about age.
"""

from __future__ import annotations

import math

RULE_DISTANCE_M: float = 9.35
RULE_SPEED_MPS: float = 0.8


def rule_fires(distance: float, speed_toward_vehicle: float, max_distance: float = RULE_DISTANCE_M,
               min_speed: float = RULE_SPEED_MPS) -> bool:
    """True when the pedestrian is closer than ``max_distance`` and approaches faster than ``min_speed``."""
    return distance < max_distance and speed_toward_vehicle > min_speed


def speed_toward_vehicle(veh_x: float, veh_y: float, ped_x: float, ped_y: float, ped_vx: float,
                         ped_vy: float) -> float:
    """⟨v_ped, unit(bumper − ped)⟩, m/s: positive when the pedestrian moves toward the vehicle's bumper."""
    dx, dy = veh_x - ped_x, veh_y - ped_y
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return 0.0
    return (ped_vx * dx + ped_vy * dy) / norm
