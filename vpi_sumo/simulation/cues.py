"""The visual-cue model: what a pedestrian looks like each step (what the renderer draws and vision must read).

Per scenario a `CueProfile` is sampled from documented probabilities per (intent, ambiguity) with age
modifiers; per step `cues_at()` turns the profile plus the behaviour's motion into `VisualCues`.

The cues carry partial, not perfect, information about intent, so that the vision ablation is not a tautology:
at `clear` ambiguity they mostly agree with the intent, at `moderate` they are mixed and may change over time, and
at `high` they mostly contradict it (a pedestrian who looks at the car and waits, then dashes).

Calibration. In PIE (`shared/pie-attributes.csv`, Rasouli et al. 2019, 1,842 pedestrians) human annotators'
mean intention estimate is 0.91 for pedestrians who crossed and 0.84 for those who did not: appearance
separates the outcomes only weakly. The base crossing rates there are 37 % (adult), 43 % (senior), 33 % (child).
The table below keeps each single cue weakly-to-moderately informative (likelihood ratios about 1.5-6 at clear,
near 1 at moderate, inverted at high). Children check traffic less often and carry phones less; seniors check
more often (age modifiers). Every number is a module constant and documented in docs/scenarios.md.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from vpi_sumo.records import VisualCues, unit_to_heading

# P(cue | intent, ambiguity). Keys: looks (checks the ego), phone, hand (raised-hand gesture),
# faces_road (body turned to the roadway while standing), switch (cues flip once mid-episode).
CUE_PROBABILITIES: dict[tuple[str, str], dict[str, float]] = {
    ("yielding", "clear"): {"looks": 0.85, "phone": 0.05, "hand": 0.02, "faces_road": 0.25, "switch": 0.0},
    ("yielding", "moderate"): {"looks": 0.55, "phone": 0.15, "hand": 0.10, "faces_road": 0.55, "switch": 0.5},
    ("yielding", "high"): {"looks": 0.25, "phone": 0.35, "hand": 0.25, "faces_road": 0.85, "switch": 0.3},
    ("non_yielding", "clear"): {"looks": 0.15, "phone": 0.45, "hand": 0.35, "faces_road": 0.90, "switch": 0.0},
    ("non_yielding", "moderate"): {"looks": 0.45, "phone": 0.25, "hand": 0.15, "faces_road": 0.60, "switch": 0.5},
    ("non_yielding", "high"): {"looks": 0.80, "phone": 0.08, "hand": 0.03, "faces_road": 0.30, "switch": 0.3},
}
AGE_MODIFIERS: dict[str, dict[str, float]] = {
    "child": {"looks": 0.7, "phone": 0.6, "hand": 1.3},
    "adult": {},
    "senior": {"looks": 1.15, "phone": 0.5, "hand": 0.8},
}
GLANCE_RATE_HZ = 0.25  # how often a pedestrian who does not check traffic still glances at the car
GLANCE_S = 0.6


@dataclass(frozen=True)
class CueProfile:
    looks: bool
    phone: bool
    hand: bool
    faces_road: bool
    switch_time: float | None  # when looks / faces_road flip (time-varying signals), None = never


def sample_profile(intent: str, ambiguity: str, age_group: str, seed: int) -> CueProfile:
    rng = random.Random(f"cues:{seed}")
    probs = dict(CUE_PROBABILITIES[(intent, ambiguity)])
    for key, factor in AGE_MODIFIERS[age_group].items():
        probs[key] = min(1.0, probs[key] * factor)
    draw = {key: rng.random() < p for key, p in probs.items()}
    switch = rng.uniform(2.0, 6.0) if draw["switch"] else None
    return CueProfile(draw["looks"], draw["phone"], draw["hand"], draw["faces_road"], switch)


class CueModel:
    """Turns a profile and the per-step motion into VisualCues; deterministic given the seed."""

    def __init__(self, profile: CueProfile, seed: int) -> None:
        self.profile = profile
        self._rng = random.Random(f"glance:{seed}")
        self._glance_left = 0.0

    def cues_at(self, t: float, dt: float, *, moving: bool, motion_heading: float, road_heading: float,
                along_heading: float, ped_xy: tuple[float, float], ego_xy: tuple[float, float],
                phase: str) -> VisualCues:
        """``motion_heading``: heading of the body when moving; ``road_heading``: facing the roadway (across
        it); ``along_heading``: parallel to the roadway on the sidewalk."""
        p = self.profile
        flipped = p.switch_time is not None and t >= p.switch_time
        looks = p.looks != flipped
        faces_road = p.faces_road != flipped
        if moving:
            body = motion_heading
        else:
            body = road_heading if faces_road or phase == "stopped" else along_heading
        to_ego = unit_to_heading(ego_xy[0] - ped_xy[0], ego_xy[1] - ped_xy[1])
        # occasional glances at the car even by those who do not "check" (cue noise)
        if self._glance_left > 0:
            self._glance_left -= dt
        elif self._rng.random() < GLANCE_RATE_HZ * dt:
            self._glance_left = GLANCE_S
        glancing = self._glance_left > 0
        if p.phone and not glancing:
            gaze = body  # head down at the phone
        elif looks or glancing:
            gaze = _clamp_head(body, to_ego)
        else:
            gaze = body
        hand = p.hand and phase in ("wait", "approach", "cross") and not p.phone
        return VisualCues(
            body_heading_deg=round(body % 360.0, 2),
            gaze_heading_deg=round(gaze % 360.0, 2),
            posture="walking" if moving else "standing",
            gesture="raised_hand" if hand else "none",
            phone=p.phone,
        )


def _clamp_head(body: float, target: float, max_turn: float = 100.0) -> float:
    """Heads turn at most ~100 degrees from the torso; beyond that the gaze stops at the limit."""
    diff = (target - body + 180.0) % 360.0 - 180.0
    return body + math.copysign(min(abs(diff), max_turn), diff)
