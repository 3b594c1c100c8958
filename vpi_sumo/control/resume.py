"""Resume conditions EMERGENCY → AUTOPILOT (paper Eqs. 6–9), pure functions.

    Resume = C_spatial ∨ C_temporal ∨ C_behavioral                                    (Eq. 6)
    C_spatial    : perpendicular distance pedestrian → planned path > 3.5·α           (Eq. 7)
    C_temporal   : v_veh < 0.1 m/s ∧ (t − t_stop) > 2.0 s ∧ d_t > 5.0·α                (Eq. 8)
    C_behavioral : ⟨v_ped, n_away⟩ > 0.5 m/s                                           (Eq. 9)

Every comparison is strict, as in the paper. Every constant is a named default and a parameter, so the
controller's config can override it.
"""

from __future__ import annotations

SPATIAL_FACTOR: float = 3.5  # × α, metres (Eq. 7): 4.9 / 3.5 / 4.2 m for child / adult / senior
STOP_SPEED_MPS: float = 0.1  # the ego counts as stopped below this speed (Eq. 8)
STOP_WAIT_S: float = 2.0  # time stopped before the temporal condition may fire (Eq. 8)
TEMPORAL_FACTOR: float = 5.0  # × α, metres (Eq. 8): 7.0 / 5.0 / 6.0 m
AWAY_SPEED_MPS: float = 0.5  # pedestrian speed away from the path toward a safe zone (Eq. 9)

#: Names returned by ``should_resume``, in the order they are checked.
RESUME_REASONS: tuple[str, str, str] = ("spatial", "temporal", "behavioral")


def c_spatial(path_offset: float, alpha: float, factor: float = SPATIAL_FACTOR) -> bool:
    """Eq. 7: the pedestrian is farther than ``factor·α`` from the ego's planned path."""
    return path_offset > factor * alpha


def c_temporal(ego_speed: float, t: float, t_stop: float | None, distance: float, alpha: float,
               stop_speed: float = STOP_SPEED_MPS, wait_s: float = STOP_WAIT_S,
               factor: float = TEMPORAL_FACTOR) -> bool:
    """Eq. 8: stopped (``v < stop_speed``) for more than ``wait_s`` with the pedestrian beyond ``factor·α``.

    ``t_stop`` is when the speed first dropped below ``stop_speed``; None (never stopped) never fires.
    """
    if t_stop is None:
        return False
    return ego_speed < stop_speed and (t - t_stop) > wait_s and distance > factor * alpha


def c_behavioral(away_speed: float, threshold: float = AWAY_SPEED_MPS) -> bool:
    """Eq. 9: the pedestrian moves away from the path, ⟨v_ped, n_away⟩ > ``threshold``."""
    return away_speed > threshold


def should_resume(*, path_offset: float, ego_speed: float, t: float, t_stop: float | None, distance: float,
                  away_speed: float, alpha: float, spatial_factor: float = SPATIAL_FACTOR,
                  stop_speed: float = STOP_SPEED_MPS, wait_s: float = STOP_WAIT_S,
                  temporal_factor: float = TEMPORAL_FACTOR, away_threshold: float = AWAY_SPEED_MPS,
                  spatial_requires_not_approaching: bool = False) -> str:
    """Eq. 6: "" when no condition holds, else the first that fired ("spatial", "temporal", "behavioral").

    ``spatial_requires_not_approaching`` (a project option, off in the literal paper form) makes C_spatial
    count only while the pedestrian is not walking toward the path (``away_speed >= 0``), so a pedestrian who
    is still on the kerb but striding into the road does not release the brakes.
    """
    spatial = c_spatial(path_offset, alpha, spatial_factor)
    if spatial and spatial_requires_not_approaching and away_speed < 0.0:
        spatial = False
    if spatial:
        return "spatial"
    if c_temporal(ego_speed, t, t_stop, distance, alpha, stop_speed, wait_s, temporal_factor):
        return "temporal"
    if c_behavioral(away_speed, away_threshold):
        return "behavioral"
    return ""
