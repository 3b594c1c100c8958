from __future__ import annotations

import dataclasses

import pandas as pd
import pytest
from evaluation_steps import drive

from vpi_sumo.errors import InputError
from vpi_sumo.evaluation.metrics import compute_episode_metrics
from vpi_sumo.evaluation.trajectory import read_trajectory


def metrics(steps, intent="non_yielding", pred="non_yielding", nominal=10.0, collision=False, **cfg):
    return compute_episode_metrics(steps, intent=intent, pred_intent=pred, nominal_speed=nominal,
                                   collision=collision, config=cfg)


def test_braking_to_stop_before_pedestrian_in_path() -> None:
    # 11 steps at 10 m/s toward a pedestrian 20 m ahead in the lane, then stopped; Euler positions: the
    # last closing step (i = 11) is at x = 5.5, d = 14.5 m, closing at 10 m/s -> TTC 1.45 s
    steps = drive([10.0] * 11 + [0.0] * 10, (20.0, 0.0), trigger_at=2, decel=[0.0] * 11 + [9.81] * 10)
    m = metrics(steps)
    assert m.min_ttc_s == pytest.approx(1.45)
    assert m.conflict and not m.collision
    assert m.triggered and m.n_triggers == 1 and m.trigger_time_s == pytest.approx(0.10)
    assert m.braked and not m.unnecessary_braking and m.max_decel_mps2 == pytest.approx(9.81)
    assert m.stopped and m.correct is True and not m.false_alarm and not m.false_negative
    assert m.min_distance_m == pytest.approx(14.5)
    assert m.emergency_time_s == pytest.approx(0.5)
    assert m.traversal_time_s is None  # stopped: never drives 65 m
    assert m.speed_maintained is False
    assert metrics(steps, conflict_ttc_s=1.4).conflict is False


def test_passing_a_pedestrian_beside_the_path_is_no_conflict_by_default() -> None:
    # pedestrian 4 m beside the path at x = 30; constant 10 m/s for 6 s
    steps = drive([10.0] * 121, (30.0, 4.0), trigger_at=20)
    m = metrics(steps, intent="yielding", pred="yielding")
    assert m.min_ttc_s is None and not m.conflict
    # literal Eq. 11 on the bumper distance: TTC = (u^2 + 16) / (10 u), minimum 0.8 s at u = 4 m
    raw = metrics(steps, intent="yielding", pred="yielding", ttc_scope="all")
    assert raw.min_ttc_s == pytest.approx(0.8, abs=0.03)  # backward difference: 0.777
    assert raw.conflict


def test_collision_counts_as_conflict_unless_configured() -> None:
    steps = drive([10.0] * 5, (30.0, 4.0))
    assert metrics(steps, collision=True).conflict
    assert not metrics(steps, collision=True, collision_is_conflict=False).conflict


def test_traversal_from_trigger_at_constant_speed() -> None:
    steps = drive([13.0] * 200, (500.0, 10.0), trigger_at=20)
    m = metrics(steps, intent="yielding", pred="yielding", nominal=13.0)
    assert m.traversal_time_s == pytest.approx(65.0 / 13.0)
    assert m.speed_maintained is True and not m.braked and not m.stopped
    # the same without a logged odometer (integrated ego speed)
    no_odo = drive([13.0] * 200, (500.0, 10.0), trigger_at=20, with_odometer=False)
    assert metrics(no_odo, nominal=13.0).traversal_time_s == pytest.approx(5.0)
    # nominal 15 m/s: 13 is outside ±10 % (1.5 m/s)
    assert metrics(steps, nominal=15.0).speed_maintained is False
    assert metrics(steps, nominal=14.4).speed_maintained is True
    assert metrics(steps, nominal=13.0, traversal_distance_m=13.0).traversal_time_s == pytest.approx(1.0)


def test_traversal_interpolates_and_slow_phase_breaks_speed_maintenance() -> None:
    # 1 s at 10 m/s, then 5 m/s: 65 m = 10 m + 55 m -> 1 + 11 = 12 s
    speeds = [10.0] * 20 + [5.0] * 400
    steps = drive(speeds, (900.0, 10.0), trigger_at=0)
    m = metrics(steps, intent="yielding", pred="yielding")
    assert m.traversal_time_s == pytest.approx(12.0)
    assert m.speed_maintained is False


def test_reference_falls_back_to_zone_entry_then_none() -> None:
    steps = drive([10.0] * 200, (900.0, 10.0), zone_at=40)
    m = metrics(steps, intent="yielding", pred=None)
    assert not m.triggered and m.trigger_time_s is None
    assert m.traversal_time_s == pytest.approx(6.5)
    assert m.correct is None and not m.false_alarm
    none = metrics(drive([10.0] * 50, (900.0, 10.0)), intent="yielding", pred=None)
    assert none.traversal_time_s is None and none.speed_maintained is None


def test_prediction_flags() -> None:
    steps = drive([10.0] * 5, (900.0, 10.0), decel=[0.0, 1.96, 1.96, 0.0, 0.0])
    fa = metrics(steps, intent="yielding", pred="non_yielding")
    assert fa.false_alarm and fa.unnecessary_braking and fa.correct is False and not fa.false_negative
    fn = metrics(steps, intent="non_yielding", pred="yielding")
    assert fn.false_negative and not fn.false_alarm and not fn.unnecessary_braking


def test_to_row_format() -> None:
    row = metrics(drive([10.0] * 5, (900.0, 10.0)), intent="yielding", pred=None).to_row()
    assert row["min_ttc_s"] == "" and row["traversal_time_s"] == "" and row["conflict"] == 0
    assert row["triggered"] == 0 and row["n_triggers"] == 0 and row["speed_maintained"] == ""


@pytest.mark.parametrize("kw, field", [
    ({"ttc_scope": "ahead"}, "metrics.ttc_scope"),
    ({"conflict_ttc_s": 0}, "metrics.conflict_ttc_s"),
    ({"traversal_distance_m": "far"}, "metrics.traversal_distance_m"),
    ({"speed_tolerance": -0.1}, "metrics.speed_tolerance"),
    ({"foo": 1}, "metrics.foo"),
])
def test_bad_config_is_input_error(kw: dict, field: str) -> None:
    with pytest.raises(InputError, match=field):
        metrics(drive([10.0] * 3, (50.0, 0.0)), **kw)


def test_bad_arguments() -> None:
    steps = drive([10.0] * 3, (50.0, 0.0))
    with pytest.raises(InputError, match="intent"):
        compute_episode_metrics(steps, intent="maybe", pred_intent=None, nominal_speed=10.0, collision=False)
    with pytest.raises(InputError, match="pred_intent"):
        compute_episode_metrics(steps, intent="yielding", pred_intent="x", nominal_speed=10.0, collision=False)
    with pytest.raises(InputError, match="nominal_speed"):
        compute_episode_metrics(steps, intent="yielding", pred_intent=None, nominal_speed=0.0, collision=False)


def test_trajectory_csv_round_trip(tmp_path) -> None:
    steps = drive([10.0] * 11 + [0.0] * 10, (20.0, 0.0), trigger_at=2, decel=[0.0] * 11 + [9.81] * 10)
    path = tmp_path / "s1__m.csv"
    pd.DataFrame([s.to_row() for s in steps]).to_csv(path, index=False)
    back = read_trajectory(path)
    assert len(back) == len(steps)
    assert metrics(back) == metrics(steps)
    with pytest.raises(InputError, match="not found"):
        read_trajectory(tmp_path / "missing.csv")
    pd.DataFrame({"time": [0.0]}).to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(InputError, match="bad.csv: missing column"):
        read_trajectory(tmp_path / "bad.csv")


def _rowwise(path) -> list:
    """The row-by-row reader the column-wise ``read_trajectory`` replaced (the reference it must equal)."""
    from vpi_sumo.records import StateVector, StepRecord

    df = pd.read_csv(path)
    opt = lambda v: None if pd.isna(v) else float(v)  # noqa: E731
    return [StepRecord(
        t=float(r.time), state=StateVector(float(r.time), float(r.veh_x), float(r.veh_y), float(r.veh_vx),
                                           float(r.veh_vy), float(r.ped_x), float(r.ped_y), float(r.ped_vx),
                                           float(r.ped_vy), float(r.distance)),
        ego_speed=float(r.ego_speed), mode=str(r.mode), tier=int(r.tier), decel_cmd=float(r.decel_cmd),
        ttc=opt(r.ttc) if "ttc" in df.columns else None, in_junction=bool(r.in_junction),
        triggered=bool(r.triggered), path_offset=float(r.path_offset), ped_in_corridor=bool(r.ped_in_corridor),
        odometer=opt(r.odometer) if "odometer" in df.columns else None,
        zone_entry=bool(r.zone_entry) if "zone_entry" in df.columns else False)
        for r in df.itertuples(index=False)]


@pytest.mark.parametrize("drop", [(), ("ttc", "odometer", "zone_entry")])
def test_trajectory_reader_equals_the_row_by_row_reader(tmp_path, drop) -> None:
    steps = drive([10.0] * 11 + [0.0] * 10, (20.0, 0.0), trigger_at=2, decel=[0.0] * 11 + [9.81] * 10)
    steps = [dataclasses.replace(s, ttc=None if i % 3 else 1.25 + i, odometer=None if i % 4 == 1 else 0.5 * i,
                                 zone_entry=i == 5, mode="EMERGENCY" if i > 10 else s.mode)
             for i, s in enumerate(steps)]
    path = tmp_path / "s1__m.csv"
    pd.DataFrame([s.to_row() for s in steps]).drop(columns=list(drop)).to_csv(path, index=False)
    got = read_trajectory(path)
    assert got == _rowwise(path)
    assert any(s.ttc is None for s in got) and (drop or any(s.ttc is not None for s in got))
    assert all(type(s.tier) is int and type(s.triggered) is bool and type(s.t) is float for s in got)
