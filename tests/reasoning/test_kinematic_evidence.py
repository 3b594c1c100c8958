"""Kinematic evidence in the ego-relative frame (pure maths, no SUMO)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vpi_sumo.errors import InputError
from vpi_sumo.reasoning.exemplars import load_exemplars
from vpi_sumo.reasoning.kinematics import kinematic_evidence, resample
from vpi_sumo.records import TrajectoryBuffer


def scene(*, ego_v=(0.0, 8.0), ped0=(6.0, 60.0), ped_v=(0.0, 0.0), dt=0.05, n=40, stop_after=None):
    """Ego driving from the origin; pedestrian from ped0 with a constant velocity (optionally stopping)."""
    frames = []
    px, py = ped0
    for i in range(n):
        t = i * dt
        vx, vy = ped_v if stop_after is None or t < stop_after else (0.0, 0.0)
        if i:
            px += vx * dt
            py += vy * dt
        ex, ey = ego_v[0] * t, ego_v[1] * t
        frames.append({"t": t, "veh_x": ex, "veh_y": ey, "veh_vx": ego_v[0], "veh_vy": ego_v[1],
                       "ped_x": px, "ped_y": py, "ped_vx": vx, "ped_vy": vy,
                       "distance": math.hypot(px - ex, py - ey)})
    return {"dt": dt, "frames": frames}


def transform(data, angle_deg, shift=(100.0, -40.0)):
    """The same scene in another ground frame (rotated + translated), like PIE vs SUMO coordinates."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    out = []
    for f in data["frames"]:
        g = dict(f)
        for x, y, shifted in (("veh_x", "veh_y", True), ("ped_x", "ped_y", True), ("veh_vx", "veh_vy", False),
                              ("ped_vx", "ped_vy", False)):
            X, Y = f[x], f[y]
            g[x], g[y] = c * X - s * Y + (shift[0] if shifted else 0), s * X + c * Y + (shift[1] if shifted else 0)
        out.append(g)
    return {"dt": data["dt"], "frames": out}


def test_standing_pedestrian_reads_zero_approach_while_ego_drives():
    ev = kinematic_evidence(scene())
    assert ev.heading_known
    assert ev.ped_speed == pytest.approx(0.0)
    assert ev.approach_speed == pytest.approx(0.0)
    assert ev.lateral_m == pytest.approx(6.0)  # right of the path (x right of a northbound ego)
    assert ev.closure_rate == pytest.approx(8.0, rel=0.05)  # all of it the ego's own motion
    assert ev.standing_fraction == 1.0


def test_pedestrian_walking_into_the_path_from_the_right():
    ev = kinematic_evidence(scene(ped_v=(-1.4, 0.0)))
    assert ev.path_approach_speed == pytest.approx(1.4, abs=1e-6)
    assert ev.ped_speed == pytest.approx(1.4, abs=1e-6)
    assert ev.direction_consistency == pytest.approx(1.0)
    assert not ev.stopped_after_moving


def test_pedestrian_walking_parallel_has_no_path_approach():
    ev = kinematic_evidence(scene(ped_v=(0.0, 1.4)))
    assert ev.ped_speed == pytest.approx(1.4, abs=1e-6)
    assert ev.path_approach_speed == pytest.approx(0.0, abs=1e-6)


def test_walk_then_stop_is_hesitation():
    ev = kinematic_evidence(scene(ped_v=(-1.2, 0.0), n=100, stop_after=3.5))
    assert ev.stopped_after_moving
    assert ev.accel_trend < -0.5
    assert ev.max_ped_speed == pytest.approx(1.2, abs=0.01)


@pytest.mark.parametrize("angle", [0.0, 37.0, 90.0, 180.0, 251.0])
def test_evidence_is_independent_of_the_ground_frame(angle):
    base = kinematic_evidence(scene(ped_v=(-1.0, 0.3))).to_json()
    moved = kinematic_evidence(transform(scene(ped_v=(-1.0, 0.3)), angle)).to_json()
    for key, value in base.items():
        if isinstance(value, float):
            assert moved[key] == pytest.approx(value, abs=2e-3), key
        else:
            assert moved[key] == value, key


@pytest.mark.parametrize("angle", [23.0, 140.0])
def test_pie_exemplar_evidence_survives_a_change_of_frame(angle):
    for ex in load_exemplars():
        a = kinematic_evidence(ex.kinematics)
        b = kinematic_evidence(transform(ex.kinematics, angle))
        assert b.approach_speed == pytest.approx(a.approach_speed, abs=1e-2)
        assert b.heading_known == a.heading_known


def test_stationary_ego_has_unknown_heading_and_uses_speed_toward_vehicle():
    ev = kinematic_evidence(scene(ego_v=(0.0, 0.0), ped0=(0.0, 8.0), ped_v=(0.0, -1.0)))
    assert not ev.heading_known and ev.lateral_m is None and ev.path_approach_speed is None
    assert ev.approach_speed == pytest.approx(1.0, abs=1e-6)


def test_buffer_and_json_give_the_same_evidence():
    data = scene(ped_v=(-0.8, 0.2))
    buf = TrajectoryBuffer.from_json(data)
    fast = kinematic_evidence(buf).to_json()
    slow = kinematic_evidence(buf.to_json()).to_json()  # to_json rounds to 4 decimals
    assert fast.keys() == slow.keys()
    for key, value in fast.items():
        assert slow[key] == (pytest.approx(value, abs=1e-3) if isinstance(value, float) else value), key


def test_noisy_velocity_columns_are_not_used():
    data = scene(ped_v=(-1.0, 0.0))
    rng = np.random.default_rng(0)
    for f in data["frames"]:
        f["ped_vx"] += float(rng.normal(0, 4))  # the PIE child log has +-4 m/s jumps
    assert kinematic_evidence(data).approach_speed == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("bad", [{"frames": []}, {"dt": 0.1, "frames": []}, {"dt": 0, "frames": [{}]},
                                 {"dt": 0.1, "frames": [{"t": 0}]}, "nope"])
def test_malformed_logs_are_input_errors(bad):
    with pytest.raises(InputError, match="kinematic_data"):
        kinematic_evidence(bad)


def test_resample_keeps_the_trigger_frame_and_caps_rows():
    data = scene(n=81)  # 0 .. 4.0 s at 20 Hz
    out = resample(data, 10.0, None)
    assert out["dt"] == pytest.approx(0.1)
    assert out["frames"][-1] == data["frames"][-1]
    assert len(out["frames"]) == 41
    capped = resample(data, 10.0, 5)
    assert [f["t"] for f in capped["frames"]] == pytest.approx([3.6, 3.7, 3.8, 3.9, 4.0])
    assert resample(data, None, None)["frames"] == data["frames"]
    assert len(resample(data, 100.0, None)["frames"]) == 81  # above the log's rate: every frame
    with pytest.raises(InputError, match="kinematic_rate_hz"):
        resample(data, 0.0, None)
    with pytest.raises(InputError, match="max_kinematic_rows"):
        resample(data, 10.0, 0)
