"""Interpretable kinematic evidence from the project's kinematic JSON, in an ego-relative frame.

The PIE exemplar logs (a world-like frame whose axes follow the recording vehicle) and the simulator's buffers
(SUMO network coordinates) share no axes. Every quantity here is therefore measured relative to the ego: the
forward axis is the ego's heading taken from its own displacement over the log, the lateral axis points to its
right, and the rest (distance, closure, speed toward the vehicle) needs no axis at all. When the ego barely
moves (two PIE logs) its heading is unknown; the lateral features are then reported as unknown and the
decision falls back on the axis-free ones.

Velocities are finite differences of positions over a short window, not the per-frame ``ped_vx`` columns,
because single-frame differences in real logs are noisy (the PIE non-yielding child jumps by ±4 m/s).
Everything here is pure: no SUMO, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from operator import attrgetter
from typing import Any

import numpy as np

from vpi_sumo.errors import InputError
from vpi_sumo.records import KINEMATIC_FIELDS, TrajectoryBuffer

#: below this mean ego speed (m/s) the ego's heading is not estimated from its displacement
MIN_EGO_SPEED_FOR_HEADING = 0.5
#: a pedestrian slower than this (m/s) is treated as standing
STANDING_SPEED = 0.3


@dataclass(frozen=True)
class KinematicEvidence:
    """Evidence at the last frame of a log (the trigger instant). None = cannot be measured from this log."""

    duration_s: float
    rows: int
    distance_m: float  # bumper-to-pedestrian distance at the last frame
    ego_speed: float  # m/s, over the recent window
    heading_known: bool
    forward_m: float | None  # pedestrian ahead of the bumper along the ego heading
    lateral_m: float | None  # signed, + = right of the ego's path
    ped_speed: float  # m/s, recent window
    ped_speed_earlier: float  # m/s, the window before it
    max_ped_speed: float  # m/s, fastest window-averaged speed in the log
    accel_trend: float  # (recent - earlier speed) / window, m/s^2; negative = slowing down
    toward_vehicle_speed: float  # pedestrian velocity toward the ego bumper, m/s (ego motion excluded)
    closure_rate: float  # -d(distance)/dt over the recent window, m/s (includes ego motion)
    path_approach_speed: float | None  # pedestrian velocity toward the ego's path line, m/s
    direction_consistency: float  # 0..1, mean resultant length of pedestrian step directions while moving
    stopped_after_moving: bool  # moved earlier (> 0.5 m/s) and stands now
    standing_fraction: float  # share of the recent 2 s spent below STANDING_SPEED

    @property
    def approach_speed(self) -> float:
        """Speed toward the ego's path when the heading is known, else toward the vehicle itself."""
        if self.path_approach_speed is not None:
            return self.path_approach_speed
        return self.toward_vehicle_speed

    def to_json(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in fields(self)}  # flat: cheaper than asdict
        for key, value in out.items():
            if isinstance(value, float):
                out[key] = round(value, 3)
        out["approach_speed"] = round(self.approach_speed, 3)
        return out


_STATE_FIELDS = attrgetter(*KINEMATIC_FIELDS)


def frames_array(data: dict[str, Any] | TrajectoryBuffer,
                 where: str = "kinematic_data") -> tuple[float, np.ndarray]:
    """(dt, array rows x 10 in KINEMATIC_FIELDS order) from the kinematic JSON or straight from a buffer
    (the closed loop's fast path: no JSON round trip); InputError if malformed."""
    try:
        if isinstance(data, TrajectoryBuffer):
            dt = float(data.dt)
            arr = np.array([_STATE_FIELDS(s) for s in data.states], dtype=float)
        else:
            dt = float(data["dt"])
            arr = np.array([[float(row[k]) for k in KINEMATIC_FIELDS] for row in data["frames"]], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{where}: not the kinematic JSON format ({exc})") from None
    if dt <= 0 or not math.isfinite(dt):
        raise InputError(f"{where}.dt: must be a positive number, got {dt}")
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise InputError(f"{where}.frames: empty")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{where}.frames: non-finite values")
    return dt, arr


def _window_velocity(pos: np.ndarray, t: np.ndarray, i0: int, i1: int) -> np.ndarray:
    span = t[i1] - t[i0]
    if i1 <= i0 or span <= 0:
        return np.zeros(2)
    return (pos[i1] - pos[i0]) / span


def _index_before(t: np.ndarray, i_end: int, seconds: float) -> int:
    """Largest index whose time is at least ``seconds`` before t[i_end] (0 if the log is shorter)."""
    target = t[i_end] - seconds + 1e-9
    idx = int(np.searchsorted(t, target, side="right")) - 1
    return max(0, min(idx, i_end))


def ego_heading(veh: np.ndarray, t: np.ndarray) -> np.ndarray | None:
    """Unit forward vector of the ego from its displacement over the log, or None when it barely moves."""
    span = t[-1] - t[0]
    if span <= 0:
        return None
    disp = veh[-1] - veh[0]
    norm = float(np.hypot(*disp))
    if norm / span < MIN_EGO_SPEED_FOR_HEADING:
        return None
    return disp / norm


def kinematic_evidence(data: dict[str, Any] | TrajectoryBuffer, *, window_s: float = 1.0) -> KinematicEvidence:
    """Compute the evidence at the last frame of a kinematic JSON log (paper Sec. 3.2 {kinematic_data})."""
    dt, arr = frames_array(data)
    t = arr[:, 0]
    if np.any(np.diff(t) <= 0):
        t = np.arange(len(arr)) * dt  # unordered or repeated stamps: fall back on the nominal period
    veh = arr[:, 1:3]
    ped = arr[:, 5:7]
    dist = arr[:, 9]
    last = len(arr) - 1

    i_rec = _index_before(t, last, window_s)
    i_ear = _index_before(t, i_rec, window_s)
    v_rec = _window_velocity(ped, t, i_rec, last)
    v_ear = _window_velocity(ped, t, i_ear, i_rec)
    ped_speed = float(np.hypot(*v_rec))
    ped_speed_earlier = float(np.hypot(*v_ear))
    span_rec = max(t[last] - t[i_rec], dt)

    # fastest window-averaged speed anywhere in the log
    step = max(1, int(round(window_s / dt)))
    if last >= step:
        seg = ped[step:] - ped[:-step]
        seg_t = t[step:] - t[:-step]
        speeds = np.hypot(seg[:, 0], seg[:, 1]) / np.maximum(seg_t, 1e-9)
        max_speed = float(speeds.max())
    else:
        max_speed = ped_speed

    to_veh = veh[last] - ped[last]
    to_veh_norm = float(np.hypot(*to_veh))
    toward_vehicle = float(v_rec @ to_veh / to_veh_norm) if to_veh_norm > 1e-6 else 0.0
    closure = float(-(dist[last] - dist[i_rec]) / span_rec) if last > i_rec else 0.0
    ego_v = _window_velocity(veh, t, i_rec, last)
    ego_speed = float(np.hypot(*ego_v))

    heading = ego_heading(veh, t)
    forward = lateral = approach = None
    if heading is not None:
        right = np.array([heading[1], -heading[0]])  # x right / y up frames: heading (0,1) -> right (1,0)
        rel_now = ped[last] - veh[last]
        forward = float(rel_now @ heading)
        lateral = float(rel_now @ right)
        # the pedestrian's own velocity toward the path line (ego motion excluded, so a standing pedestrian
        # reads 0 even while the ego drives past on a curve)
        toward_path = -np.sign(lateral) * right if abs(lateral) > 1e-6 else np.zeros(2)
        approach = float(v_rec @ toward_path)

    # direction consistency over the recent 2 s: mean resultant length of half-window step directions
    i_dir = _index_before(t, last, 2.0)
    half = max(1, step // 2)
    idx = np.arange(i_dir, last - half + 1, half)
    consistency = 0.0
    if len(idx):
        d = ped[idx + half] - ped[idx]
        n = np.hypot(d[:, 0], d[:, 1])
        moving = n / np.maximum(t[idx + half] - t[idx], 1e-9) >= STANDING_SPEED
        if moving.sum() >= 2:
            unit = d[moving] / n[moving][:, None]
            consistency = float(np.hypot(*unit.mean(axis=0)))
        elif moving.any():
            consistency = 1.0

    # hesitation: share of the recent 2 s spent below walking speed, frame by frame
    if last > i_dir:
        dd = np.diff(ped[i_dir:last + 1], axis=0)
        speeds_now = np.hypot(dd[:, 0], dd[:, 1]) / np.maximum(np.diff(t[i_dir:last + 1]), 1e-9)
        standing_fraction = float(np.mean(speeds_now < STANDING_SPEED))
    else:
        standing_fraction = 1.0

    return KinematicEvidence(
        duration_s=float(t[last] - t[0]),
        rows=len(arr),
        distance_m=float(dist[last]),
        ego_speed=ego_speed,
        heading_known=heading is not None,
        forward_m=forward,
        lateral_m=lateral,
        ped_speed=ped_speed,
        ped_speed_earlier=ped_speed_earlier,
        max_ped_speed=max_speed,
        accel_trend=float((ped_speed - ped_speed_earlier) / window_s),
        toward_vehicle_speed=toward_vehicle,
        closure_rate=closure,
        path_approach_speed=approach,
        direction_consistency=consistency,
        stopped_after_moving=bool(max_speed > 0.5 and ped_speed < STANDING_SPEED),
        standing_fraction=float(standing_fraction),
    )


def resample(data: dict[str, Any], rate_hz: float | None, max_rows: int | None) -> dict[str, Any]:
    """Thin a kinematic JSON log for a prompt: keep every k-th frame counted back from the LAST frame (the
    trigger instant is always kept), then keep only the most recent ``max_rows``. ``rate_hz`` None or at or
    above the log's own rate keeps every frame. Returns a new dict with ``dt`` updated."""
    dt = float(data["dt"])
    frames = list(data["frames"])
    k = 1
    if rate_hz is not None:
        if rate_hz <= 0:
            raise InputError(f"kinematic_rate_hz: must be > 0, got {rate_hz}")
        k = max(1, int(round((1.0 / rate_hz) / dt)))
    kept = frames[::-1][::k][::-1]
    if max_rows is not None:
        if max_rows < 1:
            raise InputError(f"max_kinematic_rows: must be >= 1, got {max_rows}")
        kept = kept[-max_rows:]
    return {"dt": round(dt * k, 6), "frames": kept}
