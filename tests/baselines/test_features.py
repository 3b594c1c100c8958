"""Features on hand-made trajectories whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vpi_sumo.baselines.features import (
    AGGREGATE_FEATURES,
    SEQUENCE_FEATURES,
    Normaliser,
    aggregate_features,
    sample_indices,
    sequence_features,
)
from vpi_sumo.baselines.synthetic import synthetic_dataset
from vpi_sumo.errors import InputError
from vpi_sumo.records import StateVector, TrajectoryBuffer

DT = 0.05


def straight_buffer(n: int, ego_v: float = 10.0, ped0: tuple[float, float] = (40.0, 3.0),
                    ped_v: tuple[float, float] = (0.0, 0.0), dt: float = DT) -> TrajectoryBuffer:
    """Ego from the origin along +x at ``ego_v``; pedestrian from ``ped0`` at constant ``ped_v``."""
    states = []
    for i in range(n):
        t = i * dt
        vx, px, py = ego_v * t, ped0[0] + ped_v[0] * t, ped0[1] + ped_v[1] * t
        states.append(StateVector(t, vx, 0.0, ego_v, 0.0, px, py, ped_v[0], ped_v[1], math.hypot(px - vx, py)))
    return TrajectoryBuffer(dt=dt, states=tuple(states))


def transform(buffer: TrajectoryBuffer, theta: float, offset: tuple[float, float],
              mirror: bool = False) -> TrajectoryBuffer:
    """The same scene in another world frame: optional mirror in y, rotation by theta, shift."""
    c, s = math.cos(theta), math.sin(theta)
    m = -1.0 if mirror else 1.0

    def pos(x: float, y: float) -> tuple[float, float]:
        y = m * y
        return c * x - s * y + offset[0], s * x + c * y + offset[1]

    def vel(x: float, y: float) -> tuple[float, float]:
        y = m * y
        return c * x - s * y, s * x + c * y

    return TrajectoryBuffer(dt=buffer.dt, states=tuple(
        StateVector(st.t, *pos(st.veh_x, st.veh_y), *vel(st.veh_vx, st.veh_vy), *pos(st.ped_x, st.ped_y),
                    *vel(st.ped_vx, st.ped_vy), st.distance)
        for st in buffer.states))


def agg(buffer: TrajectoryBuffer) -> dict[str, float]:
    return dict(zip(AGGREGATE_FEATURES, aggregate_features(buffer), strict=True))


def test_standing_pedestrian_aggregates():
    b = straight_buffer(31)  # 1.5 s; ego 40 m -> 25 m... distance falls from hypot(40, 3)
    f = agg(b)
    assert f["ped_speed_mean"] == 0.0 and f["ped_speed_std"] == 0.0
    assert f["ped_speed_max"] == 0.0 and f["ped_speed_min"] == 0.0
    assert f["direction_consistency"] == 0.0  # no motion at all
    assert f["rel_speed_mean"] == pytest.approx(10.0)
    assert f["crossing_speed_mean"] == 0.0 and f["crossing_speed_recent"] == 0.0
    assert f["lateral_offset_final"] == pytest.approx(3.0)
    d0, d1 = math.hypot(40.0, 3.0), math.hypot(25.0, 3.0)
    assert f["distance_rate"] == pytest.approx((d1 - d0) / 1.5)
    dists = [s.distance for s in b.states]
    assert f["distance_mean"] == pytest.approx(np.mean(dists))
    assert f["distance_std"] == pytest.approx(np.std(dists))


def test_crossing_pedestrian_aggregates():
    b = straight_buffer(41, ped_v=(0.0, -1.2))  # walks from y = 3 toward the ego's line at 1.2 m/s
    f = agg(b)
    assert f["ped_speed_mean"] == pytest.approx(1.2) and f["ped_speed_std"] == pytest.approx(0.0, abs=1e-12)
    assert f["ped_speed_max"] == pytest.approx(1.2) and f["ped_speed_min"] == pytest.approx(1.2)
    assert f["direction_consistency"] == pytest.approx(1.0)
    assert f["crossing_speed_mean"] == pytest.approx(1.2) and f["crossing_speed_recent"] == pytest.approx(1.2)
    assert f["rel_speed_mean"] == pytest.approx(math.hypot(10.0, 1.2))
    assert f["lateral_offset_final"] == pytest.approx(3.0 - 1.2 * 2.0)


def test_crossing_the_line_turns_the_lateral_offset_negative():
    b = straight_buffer(61, ped_v=(0.0, -2.0))  # 3 s at 2 m/s: from y = 3 to y = -3
    assert agg(b)["lateral_offset_final"] == pytest.approx(-3.0)
    seq = sequence_features(b)
    assert seq[-1, SEQUENCE_FEATURES.index("ped_lat")] == pytest.approx(-3.0)
    assert seq[-1, SEQUENCE_FEATURES.index("ped_v_cross")] == pytest.approx(2.0)


def test_direction_consistency_of_a_reversal_is_zero():
    # 1 m/s toward the road for 20 steps, then 1 m/s back for 20 (after the first state, which holds no
    # finite difference and is left out of the velocity statistics): no net motion
    states = []
    y = 3.0
    for i in range(41):
        vy = -1.0 if i < 21 else 1.0
        states.append(StateVector(i * DT, 10.0 * i * DT, 0.0, 10.0, 0.0, 40.0, y, 0.0, vy, 20.0))
        y += vy * DT
    f = agg(TrajectoryBuffer(DT, tuple(states)))
    assert f["direction_consistency"] == pytest.approx(0.0, abs=1e-12)
    assert f["crossing_speed_mean"] == pytest.approx(0.0, abs=1e-12)
    assert f["crossing_speed_recent"] == pytest.approx(-1.0)  # the last second walks back to the curb


def test_sequence_values_in_the_ego_frame():
    b = straight_buffer(100, ego_v=8.0, ped0=(50.0, -4.0), ped_v=(0.5, 1.0))
    seq = sequence_features(b)
    assert seq.shape == (40, len(SEQUENCE_FEATURES))
    last = dict(zip(SEQUENCE_FEATURES, seq[-1], strict=True))
    t = 99 * DT
    assert last["ped_lon"] == pytest.approx(50.0 + 0.5 * t - 8.0 * t)
    assert last["ped_lat"] == pytest.approx(4.0 - 1.0 * t)  # start side is the right, folded to +
    assert last["ped_v_lon"] == pytest.approx(0.5)
    assert last["ped_v_cross"] == pytest.approx(1.0)
    assert last["ped_speed"] == pytest.approx(math.hypot(0.5, 1.0))
    assert last["ego_speed"] == pytest.approx(8.0)
    assert last["distance"] == pytest.approx(b.states[-1].distance)
    assert last["distance_rate"] == pytest.approx((b.states[-1].distance - b.states[-2].distance) / DT)
    rel = np.array([b.states[-1].veh_x - b.states[-1].ped_x, b.states[-1].veh_y - b.states[-1].ped_y])
    assert last["speed_toward_vehicle"] == pytest.approx(float(np.dot([0.5, 1.0], rel / np.linalg.norm(rel))))


@pytest.mark.parametrize("theta,offset,mirror", [(0.7, (120.0, -35.0), False), (2.9, (-400.0, 8.0), True),
                                                 (-1.3, (0.0, 0.0), True)])
def test_features_do_not_depend_on_the_world_frame(theta, offset, mirror):
    b = straight_buffer(90, ego_v=7.0, ped0=(35.0, 3.5), ped_v=(0.3, -1.1))
    moved = transform(b, theta, offset, mirror)
    np.testing.assert_allclose(aggregate_features(moved), aggregate_features(b), atol=1e-9)
    np.testing.assert_allclose(sequence_features(moved), sequence_features(b), atol=1e-9)


def test_sample_indices_pad_and_truncate():
    idx = sample_indices(100, 0.05)  # stride 2 at 20 Hz for 0.1 s steps
    assert len(idx) == 40 and idx[-1] == 99 and idx[0] == 99 - 78
    assert np.all(np.diff(idx) == 2)
    short = sample_indices(10, 0.05)  # 10 states: front-padded with the first state
    assert short[-1] == 9 and list(short[-5:]) == [1, 3, 5, 7, 9] and np.all(short[:-5] == 0)
    pie = sample_indices(60, 0.1)  # the 10 fps exemplar logs are taken every frame
    assert list(pie) == list(range(20, 60))


def test_padding_repeats_the_first_state():
    b = straight_buffer(12, ped_v=(0.0, -1.0))
    seq = sequence_features(b)
    every_state = sequence_features(b, steps=12, sequence_dt=DT)  # stride 1: row i is state i
    # 12 states at stride 2 fill the last 6 steps (states 1, 3, ..., 11); the 34 before repeat state 0
    np.testing.assert_allclose(seq[:-6], np.repeat(every_state[:1], 34, axis=0))
    np.testing.assert_allclose(seq[-6:], every_state[1::2])


def test_heading_is_held_while_the_ego_stands():
    moving = straight_buffer(20, ego_v=5.0, ped0=(20.0, 3.0))
    last = moving.states[-1]
    stopped = tuple(StateVector(last.t + (i + 1) * DT, last.veh_x, 0.0, 0.0, 0.0, 20.0, 3.0, 0.0, 0.0,
                                last.distance) for i in range(20))
    seq = sequence_features(TrajectoryBuffer(DT, moving.states + stopped))
    # the lateral axis stays the one of the approach: offset 3 m, not a frame spun by a zero velocity
    np.testing.assert_allclose(seq[-20:, SEQUENCE_FEATURES.index("ped_lat")], 3.0)


def test_bad_buffers_raise_input_error():
    with pytest.raises(InputError, match="no states"):
        aggregate_features(TrajectoryBuffer(DT, ()))
    bad = StateVector(0.0, 0.0, 0.0, float("nan"), 0.0, 1.0, 1.0, 0.0, 0.0, 1.4)
    with pytest.raises(InputError, match="non-finite"):
        sequence_features(TrajectoryBuffer(DT, (bad,)))


def test_velocity_statistics_skip_the_first_state():
    b = straight_buffer(21, ped_v=(0.0, -1.0))
    first = b.states[0]
    zeroed = TrajectoryBuffer(DT, (StateVector(first.t, first.veh_x, first.veh_y, first.veh_vx, first.veh_vy,
                                               first.ped_x, first.ped_y, 0.0, 0.0, first.distance),
                                   *b.states[1:]))
    f = agg(zeroed)
    assert f["ped_speed_min"] == pytest.approx(1.0) and f["ped_speed_std"] == pytest.approx(0.0, abs=1e-12)


def test_a_placement_jump_cuts_the_track():
    b = straight_buffer(30, ped_v=(0.0, -1.0))
    # the first state has the pedestrian at its spawn point 140 m away; the second is its real start
    s0, s1 = b.states[0], b.states[1]
    spawn = StateVector(s0.t, s0.veh_x, s0.veh_y, s0.veh_vx, s0.veh_vy, 180.0, 3.0, 0.0, 0.0, 180.0)
    jump = StateVector(s1.t, s1.veh_x, s1.veh_y, s1.veh_vx, s1.veh_vy, s1.ped_x, s1.ped_y,
                       (s1.ped_x - 180.0) / DT, (s1.ped_y - 3.0) / DT, s1.distance)
    glitched = TrajectoryBuffer(DT, (spawn, jump, *b.states[2:]))
    start = StateVector(s1.t, s1.veh_x, s1.veh_y, s1.veh_vx, s1.veh_vy, s1.ped_x, s1.ped_y, 0.0, 0.0,
                        s1.distance)
    clean = TrajectoryBuffer(DT, (start, *b.states[2:]))  # the track from its real start, no velocity yet
    np.testing.assert_allclose(aggregate_features(glitched), aggregate_features(clean), atol=1e-12)
    np.testing.assert_allclose(sequence_features(glitched), sequence_features(clean), atol=1e-12)
    assert agg(glitched)["ped_speed_max"] == pytest.approx(1.0)


def test_single_state_buffer_has_finite_features():
    b = straight_buffer(1)
    assert np.all(np.isfinite(aggregate_features(b)))
    assert np.all(np.isfinite(sequence_features(b)))


def test_normaliser_z_scores_and_keeps_constant_features_finite():
    x = np.array([[[1.0, 5.0], [3.0, 5.0]], [[5.0, 5.0], [7.0, 5.0]]])
    norm = Normaliser.fit(x)
    z = norm(x)
    assert z[..., 0].mean() == pytest.approx(0.0) and z[..., 0].std() == pytest.approx(1.0)
    assert np.all(z[..., 1] == 0.0)


def test_synthetic_intents_differ_in_crossing_speed():
    data = synthetic_dataset(40, seed=3)
    i = AGGREGATE_FEATURES.index("crossing_speed_recent")
    ny = [aggregate_features(s.buffer)[i] for s in data if s.intent == "non_yielding"]
    y = [aggregate_features(s.buffer)[i] for s in data if s.intent == "yielding"]
    assert min(ny) > 0.5 and max(abs(v) for v in y) < 0.3
