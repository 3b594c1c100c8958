"""Plain records that flow between the layers of the closed loop.

Data flows one way: SUMO state -> perception -> reasoning -> control -> SUMO. Each layer reads and writes
only these records, so the renderer, the vision describers, the reasoners, the supervised baselines and the
sweep runner plug in without knowing about each other or about libsumo.

Conventions (world frame = SUMO network coordinates, metres):
- headings are degrees in SUMO's convention: 0 = north (+y), clockwise positive, so east (+x) is 90;
- speeds in m/s, times in s, distances in m;
- intents are ``"yielding"`` / ``"non_yielding"``; age groups ``"child"`` / ``"adult"`` / ``"senior"``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

AgeGroup = Literal["child", "adult", "senior"]
Intent = Literal["yielding", "non_yielding"]
Ambiguity = Literal["clear", "moderate", "high"]

AGE_GROUPS: tuple[AgeGroup, ...] = ("child", "adult", "senior")
#: α_demo per age group (paper: child < 18 → 1.4, adult 18–65 → 1.0, senior > 65 → 1.2): the tiered controller
#: scales its braking margins by it (control/tiers.py), and it orders the groups by caution where two age
#: estimates disagree (reasoning/age.py)
ALPHA_DEMO: dict[AgeGroup, float] = {"child": 1.4, "adult": 1.0, "senior": 1.2}
INTENTS: tuple[Intent, ...] = ("yielding", "non_yielding")
AMBIGUITIES: tuple[Ambiguity, ...] = ("clear", "moderate", "high")


def heading_to_unit(heading_deg: float) -> tuple[float, float]:
    """Unit vector (x, y) of a SUMO heading (0 = north, clockwise)."""
    rad = math.radians(heading_deg)
    return math.sin(rad), math.cos(rad)


def unit_to_heading(dx: float, dy: float) -> float:
    """SUMO heading in [0, 360) of the direction (dx, dy)."""
    return math.degrees(math.atan2(dx, dy)) % 360.0


# --------------------------------------------------------------------------------------------------------------
# Perception: the state vector s_t and the trajectory buffer ({kinematic_data})
# --------------------------------------------------------------------------------------------------------------

KINEMATIC_FIELDS: tuple[str, ...] = (
    "t", "veh_x", "veh_y", "veh_vx", "veh_vy", "ped_x", "ped_y", "ped_vx", "ped_vy", "distance",
)


@dataclass(slots=True)
class StateVector:
    """s_t = (x_veh, y_veh, v_veh_x, v_veh_y, x_ped, y_ped, v_ped_x, v_ped_y, d_t) at time t (paper Sec. 3.1).

    The vehicle point is SUMO's vehicle position, the front bumper; pedestrian velocity is the finite
    difference of positions; ``distance`` is the bumper-to-pedestrian distance d_t. Treat as immutable (not
    frozen only because frozen dataclasses cost ~7x more to build, and the loop builds one per step).
    """

    t: float
    veh_x: float
    veh_y: float
    veh_vx: float
    veh_vy: float
    ped_x: float
    ped_y: float
    ped_vx: float
    ped_vy: float
    distance: float

    def to_json(self) -> dict[str, float]:
        return {k: round(float(getattr(self, k)), 4) for k in KINEMATIC_FIELDS}

    @classmethod
    def from_json(cls, row: dict[str, Any]) -> StateVector:
        return cls(**{k: float(row[k]) for k in KINEMATIC_FIELDS})


@dataclass(frozen=True)
class TrajectoryBuffer:
    """Every state from episode start t0 to the trigger, temporally ordered; ``dt`` is the sample period.

    ``to_json()`` is the project's kinematic JSON format, shared by the simulator's buffers and the
    real-world PIE exemplars (which are 10 fps, dt = 0.1):
    ``{"dt": 0.05, "frames": [{"t": ..., "veh_x": ..., ..., "distance": ...}, ...]}``.
    """

    dt: float
    states: tuple[StateVector, ...]

    def to_json(self) -> dict[str, Any]:
        return {"dt": self.dt, "frames": [s.to_json() for s in self.states]}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> TrajectoryBuffer:
        return cls(dt=float(data["dt"]), states=tuple(StateVector.from_json(r) for r in data["frames"]))

    def __len__(self) -> int:
        return len(self.states)


# --------------------------------------------------------------------------------------------------------------
# Simulation ground truth: per-step visual cues of a pedestrian (what the renderer draws)
# --------------------------------------------------------------------------------------------------------------

Posture = Literal["walking", "standing"]
Gesture = Literal["none", "raised_hand"]


@dataclass(frozen=True, slots=True)
class VisualCues:
    """Visible attributes of one pedestrian at one step, produced by the cue model (simulation/cues.py).

    They carry partial, not perfect, information about intent. ``gaze_heading_deg`` is the world heading of
    the head (where the pedestrian looks); ``body_heading_deg`` the world heading of the torso.
    """

    body_heading_deg: float
    gaze_heading_deg: float
    posture: Posture
    gesture: Gesture
    phone: bool


# --------------------------------------------------------------------------------------------------------------
# What the renderer draws: one snapshot of the scene
# --------------------------------------------------------------------------------------------------------------

VehicleKind = Literal["ego", "vehicle", "parked"]


@dataclass(frozen=True, slots=True)
class VehicleView:
    """A vehicle as a box. (x, y) is the FRONT-BUMPER centre (SUMO's position); heading as above."""

    id: str
    kind: VehicleKind
    x: float
    y: float
    heading_deg: float
    length: float = 4.6
    width: float = 1.9
    height: float = 1.5
    speed: float = 0.0
    color: tuple[int, int, int] = (90, 90, 200)  # BGR for OpenCV

    def centre(self) -> tuple[float, float]:
        ux, uy = heading_to_unit(self.heading_deg)
        return self.x - ux * self.length / 2.0, self.y - uy * self.length / 2.0


@dataclass(frozen=True, slots=True)
class PedestrianView:
    """A pedestrian as the renderer draws it: position (ground contact point), size by age, and cues."""

    id: str
    x: float
    y: float
    height_m: float
    shoulder_width_m: float
    age_group: AgeGroup
    cues: VisualCues
    walk_phase: float = 0.0  # radians, advances with distance walked; swings legs and arms
    stooped: bool = False
    cane: bool = False
    is_target: bool = True


@dataclass(frozen=True)
class SceneSnapshot:
    """Everything dynamic the renderers need at one instant (static geometry comes from the network)."""

    t: float
    ego: VehicleView
    vehicles: tuple[VehicleView, ...] = ()
    pedestrians: tuple[PedestrianView, ...] = ()
    # recent positions per pedestrian id (oldest first), for the top-down view
    tracks: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    # the ego's planned path as a polyline (world frame), for the top-down corridor
    ego_path: tuple[tuple[float, float], ...] = ()
    path_half_width: float = 1.75
    alpha: float = 1.0  # the α in force (shown in the top-down view's label)
    trigger_radius: float = 15.0
    tier_radii: tuple[float, ...] = ()  # Table 2 tier bounds around the bumper for that α (top-down rings)


# --------------------------------------------------------------------------------------------------------------
# Vision: the structured description of a frame
# --------------------------------------------------------------------------------------------------------------


@dataclass
class PedestrianObservation:
    """One pedestrian as a describer read it from an image. Free-text fields use short fixed phrases."""

    location: str = ""  # e.g. "right side, 12 m ahead"
    bbox: tuple[int, int, int, int] | None = None  # x0, y0, x1, y1 in pixels
    distance_m: float | None = None
    lateral_m: float | None = None  # + = right of the camera axis
    height_m: float | None = None
    orientation: str = ""  # "facing the roadway" | "parallel to the roadway" | "facing away from the roadway"
    gaze: str = ""  # "toward the vehicle" | "toward the roadway" | "away" | "down"
    posture: str = ""  # "walking" | "standing"
    gesture: str = ""  # "raised hand" | "none"
    distraction: str = ""  # "phone" | "none"
    proximity: str = ""  # "on the crosswalk" | "at the curb" | "on the sidewalk" | "in the roadway"
    demographic: AgeGroup | None = None
    occluded: bool | None = False  # None: the text does not say
    confidence: float = 0.0


@dataclass
class Description:
    """The paper's structured scene description: text (what a VLM would write) plus parsed fields
    (``vpi_sumo.description`` writes and reads the text)."""

    text: str
    pedestrians: list[PedestrianObservation] = field(default_factory=list)  # target (nearest) first
    demographic: AgeGroup | None = None  # from the "Demographic:" line
    reported_count: int | None = None  # the number on the "Pedestrians:" line; None when the text has none
    confidence: float = 0.0
    source: str = ""  # describer name, e.g. "builtin" or "openai:Qwen/Qwen3-VL-8B-Instruct"
    latency_s: float = 0.0

    @property
    def pedestrian_count(self) -> int:
        return len(self.pedestrians)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


# --------------------------------------------------------------------------------------------------------------
# Reasoning: the decision at the trigger
# --------------------------------------------------------------------------------------------------------------


@dataclass
class Decision:
    """A reasoner's answer. ``fallback`` is True when the answer was unusable and the conservative default
    (non-yielding) was applied; ``fallback_reason`` says why. ``extras`` carries log-only details
    (model, prompt digest, token counts, reasoning text) for ``decisions.jsonl``."""

    intent: Intent
    age_group: AgeGroup | None = None
    visual_analysis: str = ""
    kinematic_analysis: str = ""
    decision_text: str = ""
    reason: str = ""
    raw_text: str = ""
    latency_s: float = 0.0
    fallback: bool = False
    fallback_reason: str = ""
    extras: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def conservative(cls, reason: str, **kw: Any) -> Decision:
        """The paper's conservative fallback: treat as Non-Yielding (brake), record why."""
        return cls(intent="non_yielding", fallback=True, fallback_reason=reason, **kw)


# --------------------------------------------------------------------------------------------------------------
# One step of an episode's log (trajectories/<scenario>__<method>.csv) — what the metrics read
# --------------------------------------------------------------------------------------------------------------


@dataclass(slots=True)
class StepRecord:
    """One 20 Hz row of an episode. ``state`` is s_t; ``ttc`` is Eq. 11 (None when undefined)."""

    t: float
    state: StateVector
    ego_speed: float  # |v_veh|, m/s
    mode: str  # "AUTOPILOT" | "EMERGENCY"
    tier: int  # 0..4
    decel_cmd: float  # commanded deceleration, m/s^2 (0 when SUMO drives)
    ttc: float | None
    in_junction: bool
    triggered: bool  # the trigger (Eq. 2) fired on this step
    path_offset: float  # perpendicular distance pedestrian -> ego planned path (m)
    ped_in_corridor: bool  # pedestrian inside the ego's path corridor ahead of the ego
    # metres travelled by the ego since episode start (None: not recorded; metrics then integrate ego_speed)
    odometer: float | None = None
    # traversal reference point when nothing triggers: the ego's first in-junction step within the 15 m zone
    zone_entry: bool = False

    def to_values(self) -> list[Any]:
        """The trajectory CSV row, in ``STEP_COLUMNS`` order (``to_row`` without the dict). The sweep writes
        its rows with ``step_rows``, which must give the same values (``tests/test_step_rows.py``)."""
        st = self.state
        return [round(self.t, 3), *(round(float(getattr(st, k)), 4) for k in _STATE_COLUMNS),
                round(self.ego_speed, 4), self.mode, self.tier, round(self.decel_cmd, 4),
                "" if self.ttc is None else round(self.ttc, 4), int(self.in_junction), int(self.triggered),
                round(self.path_offset, 4), int(self.ped_in_corridor),
                "" if self.odometer is None else round(self.odometer, 4), int(self.zone_entry)]

    def to_row(self) -> dict[str, Any]:
        return dict(zip(STEP_COLUMNS, self.to_values(), strict=True))


_STATE_COLUMNS: tuple[str, ...] = tuple(k for k in KINEMATIC_FIELDS if k != "t")


def _rounded(values: list[Any], digits: int) -> list[float]:
    """``[round(float(v), digits) for v in values]``, vectorised. Away from a half, numpy's scaled rounding picks
    the same integer N as Python's correctly rounded ``round``, and N / 10**digits is one correctly rounded
    division, so both give the same float; where the scaled value lies near a half (and for nan / inf and
    values beyond 2**52 scaled) Python's own ``round`` decides."""
    import numpy as np  # noqa: PLC0415

    x = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        scaled = x * 10.0**digits
        # near a half, not finite, or too large for the scaled value to hold its fraction
        near_half = ~((np.abs(scaled - np.floor(scaled) - 0.5) > 1e-6) & (np.abs(scaled) < 2.0**52))
        out = np.round(x, digits).tolist()
    for i in np.flatnonzero(near_half).tolist():
        out[i] = round(float(values[i]), digits)
    return out


def step_rows(steps: list[StepRecord]) -> list[tuple[Any, ...]]:
    """The trajectory CSV rows of ``steps``, equal value for value to ``[s.to_values() for s in steps]`` and
    built column by column (a sweep writes hundreds of thousands of them)."""
    states = [s.state for s in steps]
    ttc = _rounded([math.nan if s.ttc is None else s.ttc for s in steps], 4)
    odo = _rounded([math.nan if s.odometer is None else s.odometer for s in steps], 4)
    columns: list[list[Any]] = [
        _rounded([s.t for s in steps], 3),
        *(_rounded([getattr(st, k) for st in states], 4) for k in _STATE_COLUMNS),
        _rounded([s.ego_speed for s in steps], 4),
        [s.mode for s in steps],
        [s.tier for s in steps],
        _rounded([s.decel_cmd for s in steps], 4),
        ["" if s.ttc is None else v for s, v in zip(steps, ttc, strict=True)],
        [int(s.in_junction) for s in steps],
        [int(s.triggered) for s in steps],
        _rounded([s.path_offset for s in steps], 4),
        [int(s.ped_in_corridor) for s in steps],
        ["" if s.odometer is None else v for s, v in zip(steps, odo, strict=True)],
        [int(s.zone_entry) for s in steps],
    ]
    return list(zip(*columns, strict=True))


#: the state vector s_t in a trajectory CSV, in ``StateVector``'s field order (its ``t`` is the ``time`` column)
STATE_CSV_COLUMNS: tuple[str, ...] = ("time", *_STATE_COLUMNS)
#: the columns of a trajectory CSV (``StepRecord.to_row``)
STEP_COLUMNS: tuple[str, ...] = (*STATE_CSV_COLUMNS, "ego_speed", "mode", "tier", "decel_cmd", "ttc",
                                 "in_junction", "triggered", "path_offset", "ped_in_corridor", "odometer",
                                 "zone_entry")
