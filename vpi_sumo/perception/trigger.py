"""The event trigger of Eq. 2: Trigger = (d_t < 15 m) AND IsJunction(p_veh) AND NOT HasTriggered."""

from __future__ import annotations

from dataclasses import dataclass

TRIGGER_RADIUS_M = 15.0


def is_junction_lane(lane_id: str) -> bool:
    """IsJunction by lane: SUMO's internal (junction) lanes have ids starting with ':'."""
    return lane_id.startswith(":")


def trigger_fires(distance: float, in_junction: bool, has_triggered: bool,
                  radius: float = TRIGGER_RADIUS_M) -> bool:
    """Eq. 2."""
    return distance < radius and in_junction and not has_triggered


@dataclass
class TriggerState:
    """HasTriggered with its reset on resume (EMERGENCY -> AUTOPILOT) and a cap on calls per episode."""

    radius: float = TRIGGER_RADIUS_M
    max_triggers: int = 3
    has_triggered: bool = False
    count: int = 0

    def check(self, distance: float, in_junction: bool) -> bool:
        if self.count >= self.max_triggers:
            return False
        if trigger_fires(distance, in_junction, self.has_triggered, self.radius):
            self.has_triggered = True
            self.count += 1
            return True
        return False

    def reset(self) -> None:
        self.has_triggered = False
