"""Features the supervised baselines read from a trajectory buffer (paper Sec. 4, Table 3 baselines).

Two views of the same buffer (20 Hz states from episode start to the trigger, world = SUMO network frame):

- ``aggregate_features``: the SVM's 12 aggregate features (mean / std of pedestrian speed and of distance,
  speed extrema, relative velocity, direction consistency, distance change rate, approach toward the ego's
  path). Names in ``AGGREGATE_FEATURES``. Statistics of the pedestrian's velocity leave out the first state,
  whose finite-difference velocity is zero by construction.
- ``sequence_features``: the BiLSTM's and CAPformer's 40 steps x 9 features, sampled every ``sequence_dt``
  seconds back from the trigger. Names in ``SEQUENCE_FEATURES``.

Placement jumps. The simulator may move a pedestrian from its spawn point to its start position after the
first state; the finite difference then shows an impossible speed. The track is read from the last such
jump on (see ``buffer_array``).

Frame invariance. A world frame is arbitrary (the same crossing can face north or east, start at any
network offset), so every directional quantity is expressed in the ego frame: the longitudinal axis is the
ego's heading taken from its velocity, the lateral axis its normal. Where the ego is (nearly) stopped its
last known heading is carried forward (and the first known heading carried back); if it never moves, the
direction from the bumper to the pedestrian at the first state stands in. Left and right are folded
together: lateral quantities are signed relative to the side of the ego's line of travel on which the
pedestrian was at the first state of the buffer (its "start side"). The lateral offset is positive while
the pedestrian is on its start side and negative once it has crossed the line; the crossing velocity is
positive toward (and over) the line. So a pedestrian stepping off the left curb looks like one stepping
off the right curb.

Everything here is pure numpy and needs no SUMO, torch or scikit-learn.
"""

from __future__ import annotations

import math

import numpy as np

from vpi_sumo.errors import InputError
from vpi_sumo.records import TrajectoryBuffer

#: below this ego speed (m/s) the velocity gives no usable heading
HEADING_MIN_SPEED = 0.1
#: window (s) before the trigger for the "recent" approach speed
RECENT_WINDOW_S = 1.0
#: a finite-difference pedestrian speed above this (m/s) is a placement jump, not walking or running
PED_JUMP_SPEED = 10.0

AGGREGATE_FEATURES: tuple[str, ...] = (
    "ped_speed_mean",  # mean |v_ped| (m/s)
    "ped_speed_std",  # std |v_ped| (m/s)
    "distance_mean",  # mean d_t (m)
    "distance_std",  # std d_t (m)
    "ped_speed_max",  # max |v_ped| (m/s)
    "ped_speed_min",  # min |v_ped| (m/s)
    "rel_speed_mean",  # mean |v_veh - v_ped| (m/s), the relative velocity
    "direction_consistency",  # |sum v_ped| / sum |v_ped| in [0, 1]; 1 = straight line, 0 = no net motion
    "distance_rate",  # (d_last - d_first) / (t_last - t_first) (m/s), negative = closing
    "crossing_speed_mean",  # mean lateral speed from the start side toward the ego's line (m/s)
    "crossing_speed_recent",  # the same over the last RECENT_WINDOW_S before the trigger (m/s)
    "lateral_offset_final",  # lateral offset from the ego's line at the trigger, + = start side (m)
)

SEQUENCE_FEATURES: tuple[str, ...] = (
    "ped_lon",  # pedestrian position ahead of the bumper along the ego heading (m)
    "ped_lat",  # lateral offset from the ego's line of travel, + = the pedestrian's start side (m)
    "ped_v_lon",  # pedestrian velocity along the ego heading (m/s)
    "ped_v_cross",  # pedestrian lateral velocity from its start side toward the ego's line (m/s)
    "ped_speed",  # |v_ped| (m/s)
    "ego_speed",  # |v_veh| (m/s)
    "distance",  # d_t, bumper to pedestrian (m)
    "distance_rate",  # d(d_t)/dt by finite difference (m/s), negative = closing
    "speed_toward_vehicle",  # <v_ped, unit(bumper - ped)> (m/s), the rule-based baseline's quantity
)

SEQUENCE_STEPS = 40
SEQUENCE_DT = 0.1


def buffer_array(buffer: TrajectoryBuffer) -> np.ndarray:
    """The buffer as an (N, 10) float array in ``KINEMATIC_FIELDS`` order; InputError if empty or not finite.

    A pedestrian that moves faster than ``PED_JUMP_SPEED`` between two states was put there by the
    simulator (e.g. moved from its spawn point to its start position), so the states before the last such
    jump do not belong to its track: the array starts at the jump, whose velocity is zeroed like a first
    state's.
    """
    if len(buffer) == 0:
        raise InputError("trajectory buffer: no states (the model needs at least one)")
    arr = np.array(
        [(s.t, s.veh_x, s.veh_y, s.veh_vx, s.veh_vy, s.ped_x, s.ped_y, s.ped_vx, s.ped_vy, s.distance)
         for s in buffer.states],
        dtype=np.float64,
    )
    if not np.all(np.isfinite(arr)):
        raise InputError("trajectory buffer: a state holds a non-finite value")
    jumps = np.flatnonzero(np.hypot(arr[:, 7], arr[:, 8]) > PED_JUMP_SPEED)
    if len(jumps):
        arr = arr[int(jumps[-1]):].copy()
        arr[0, 7:9] = 0.0
    return arr


def ego_headings(veh_v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit ego heading per step from its velocity (N, 2), holding the last valid heading while stopped.

    ``fallback`` (2,) is used only when the ego never reaches ``HEADING_MIN_SPEED``.
    """
    speed = np.linalg.norm(veh_v, axis=1)
    valid = speed >= HEADING_MIN_SPEED
    out = np.empty_like(veh_v)
    if not valid.any():
        norm = float(np.linalg.norm(fallback))
        unit = fallback / norm if norm > 1e-9 else np.array([0.0, 1.0])
        out[:] = unit
        return out
    first = int(np.argmax(valid))
    current = veh_v[first] / speed[first]
    for i in range(len(veh_v)):
        if valid[i]:
            current = veh_v[i] / speed[i]
        out[i] = current
    return out


def ego_frame(arr: np.ndarray) -> dict[str, np.ndarray]:
    """Per-step ego-frame quantities from a buffer array (see the module docstring)."""
    veh_p, veh_v = arr[:, 1:3], arr[:, 3:5]
    ped_p, ped_v = arr[:, 5:7], arr[:, 7:9]
    rel = ped_p - veh_p
    heading = ego_headings(veh_v, fallback=rel[0])
    normal = np.stack([-heading[:, 1], heading[:, 0]], axis=1)  # heading rotated +90 deg (to the left)
    lon = np.einsum("ij,ij->i", rel, heading)
    lat = np.einsum("ij,ij->i", rel, normal)
    v_lon = np.einsum("ij,ij->i", ped_v, heading)
    v_lat = np.einsum("ij,ij->i", ped_v, normal)
    # fold left and right: + = the side the pedestrian started on (first state off the line)
    off_line = np.abs(lat) > 1e-6
    side = float(np.sign(lat[int(np.argmax(off_line))])) if off_line.any() else 1.0
    dist = arr[:, 9]
    to_vehicle = -rel
    to_vehicle_norm = np.linalg.norm(to_vehicle, axis=1)
    unit_to_vehicle = np.divide(to_vehicle, to_vehicle_norm[:, None], out=np.zeros_like(to_vehicle),
                                where=to_vehicle_norm[:, None] > 1e-9)
    return {
        "lon": lon,
        "lat": side * lat,
        "v_lon": v_lon,
        "v_cross": -side * v_lat,
        "ped_speed": np.linalg.norm(ped_v, axis=1),
        "ego_speed": np.linalg.norm(veh_v, axis=1),
        "rel_speed": np.linalg.norm(veh_v - ped_v, axis=1),
        "distance": dist,
        "distance_rate": finite_rate(dist, arr[:, 0]),
        "speed_toward_vehicle": np.einsum("ij,ij->i", ped_v, unit_to_vehicle),
    }


def finite_rate(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Backward finite difference dv/dt per step; the first step copies the second (0 for one state)."""
    rate = np.zeros_like(values)
    if len(values) < 2:
        return rate
    dt = np.diff(t)
    dt = np.where(np.abs(dt) > 1e-9, dt, np.nan)
    rate[1:] = np.nan_to_num(np.diff(values) / dt, nan=0.0)
    rate[0] = rate[1]
    return rate


def aggregate_features(buffer: TrajectoryBuffer) -> np.ndarray:
    """The 12 aggregate features of ``AGGREGATE_FEATURES`` (the SVM's input, Table 3), shape (12,)."""
    arr = buffer_array(buffer)
    f = ego_frame(arr)
    t = arr[:, 0]
    # pedestrian-velocity statistics skip the first state: its finite difference has no predecessor and
    # perception sets it to zero, which would pin the speed minimum at 0 for every buffer
    moving = slice(1, None) if len(arr) > 1 else slice(None)
    ped_v = arr[moving, 7:9]
    speed = f["ped_speed"][moving]
    crossing = f["v_cross"][moving]
    path_length = float(speed.sum())
    consistency = float(np.linalg.norm(ped_v.sum(axis=0)) / path_length) if path_length > 1e-9 else 0.0
    span = float(t[-1] - t[0])
    dist = f["distance"]
    distance_rate = float((dist[-1] - dist[0]) / span) if span > 1e-9 else 0.0
    recent = t[moving] >= t[-1] - RECENT_WINDOW_S + 1e-9
    return np.array([
        speed.mean(), speed.std(), dist.mean(), dist.std(), speed.max(), speed.min(),
        f["rel_speed"].mean(), consistency, distance_rate,
        crossing.mean(), crossing[recent].mean(), f["lat"][-1],
    ], dtype=np.float64)


def sample_indices(n: int, dt: float, steps: int = SEQUENCE_STEPS, sequence_dt: float = SEQUENCE_DT) -> np.ndarray:
    """Indices of the ``steps`` states fed to a sequence model, oldest first, ending at the trigger.

    States are taken every ``round(sequence_dt / dt)`` samples (every 2nd at 20 Hz for 0.1 s, so 40 steps
    cover the last 3.9 s; the 10 fps PIE logs are taken as they are). A buffer shorter than that is padded
    at the front by repeating its first state (so the most recent states keep fixed positions); a longer one
    is truncated, keeping the most recent.
    """
    if n <= 0:
        raise InputError("trajectory buffer: no states (the model needs at least one)")
    stride = max(1, int(round(sequence_dt / dt))) if dt > 0 else 1
    idx = (n - 1) - stride * np.arange(steps)[::-1]
    return np.clip(idx, 0, n - 1)


def sequence_features(buffer: TrajectoryBuffer, steps: int = SEQUENCE_STEPS,
                      sequence_dt: float = SEQUENCE_DT) -> np.ndarray:
    """The (steps, 9) sequence of ``SEQUENCE_FEATURES`` (the BiLSTM's / CAPformer's input, Table 3), raw units.

    Normalisation is not applied here: the models fit a per-feature z-score on their training set and store
    it with the weights (see ``Normaliser``).
    """
    arr = buffer_array(buffer)
    f = ego_frame(arr)
    cols = np.stack([f["lon"], f["lat"], f["v_lon"], f["v_cross"], f["ped_speed"], f["ego_speed"],
                     f["distance"], f["distance_rate"], f["speed_toward_vehicle"]], axis=1)
    return cols[sample_indices(len(arr), buffer.dt, steps, sequence_dt)]


class Normaliser:
    """Per-feature z-score fitted on a training set: (x - mean) / std over every sample (and step).

    A feature that is constant on the training set keeps std 1 so it maps to 0 instead of dividing by 0.
    """

    def __init__(self, mean: np.ndarray, std: np.ndarray) -> None:
        self.mean = np.asarray(mean, dtype=np.float64)
        self.std = np.asarray(std, dtype=np.float64)

    @classmethod
    def fit(cls, x: np.ndarray) -> Normaliser:
        flat = x.reshape(-1, x.shape[-1])
        std = flat.std(axis=0)
        return cls(flat.mean(axis=0), np.where(std > 1e-9, std, 1.0))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mean) / self.std


def describe_features(names: tuple[str, ...], values: np.ndarray) -> str:
    """``name=value`` pairs for a decision's text (the features a model saw)."""
    pairs = zip(names, values, strict=True)
    return ", ".join(f"{n}={v:.2f}" if math.isfinite(v) else f"{n}=nan" for n, v in pairs)
