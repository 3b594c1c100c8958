from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from vpi_sumo.control.base import ControlInput
from vpi_sumo.control.controller import TieredController
from vpi_sumo.control.tiers import tier_decel, tier_for_distance
from vpi_sumo.records import Decision

distances = st.floats(min_value=0.0, max_value=60.0, allow_nan=False)
alphas = st.floats(min_value=0.5, max_value=2.0, allow_nan=False)


@given(d1=distances, d2=distances, alpha=alphas)
def test_tier_never_milder_when_closer(d1: float, d2: float, alpha: float) -> None:
    near, far = sorted((d1, d2))
    assert tier_for_distance(near, alpha)[0] >= tier_for_distance(far, alpha)[0]


@given(d=distances, a1=alphas, a2=alphas)
def test_larger_alpha_never_brakes_less(d: float, a1: float, a2: float) -> None:
    lo, hi = sorted((a1, a2))
    assert tier_for_distance(d, hi)[1] >= tier_for_distance(d, lo)[1]


@settings(max_examples=60)
@given(v=st.floats(min_value=0.0, max_value=20.0), d=distances,
       age=st.sampled_from(["child", "adult", "senior", None]))
def test_emergency_command_is_exact_and_non_negative(v: float, d: float, age: str | None) -> None:
    c = TieredController(TieredController.default_config())
    # offsets and speeds chosen so no resume condition can hold
    cmd = c.step(ControlInput(t=0.0, dt=0.05, ego_speed=v, distance=d, path_offset=0.0, away_speed=0.0,
                              speed_toward_vehicle=0.0, decision=Decision(intent="non_yielding", age_group=age),
                              has_triggered=True))
    assert cmd.mode == "EMERGENCY"
    assert cmd.decel == tier_decel(cmd.tier)
    assert cmd.speed_command == max(0.0, v - cmd.decel * 0.05)
