"""``records.step_rows`` (the sweep's trajectory writer) equals ``StepRecord.to_values`` value for value."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from vpi_sumo.records import StateVector, StepRecord, _rounded, step_rows

# decimals that sit exactly on a rounding half in decimal (where numpy's scaled rounding and Python's differ)
HALVES = [k / 10000 + 0.00005 for k in range(-3000, 3000, 7)] + [0.12345, 2.675, 1.0005, -0.00005, 0.0005]
SPECIAL = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-12, -1e-12, 123456.78905]


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), max_size=200))
@settings(max_examples=200, deadline=None)
def test_rounded_is_pythons_round(values: list[float]) -> None:
    for digits in (3, 4):
        assert [repr(v) for v in _rounded(values, digits)] == [repr(round(v, digits)) for v in values]


def test_rounded_on_decimal_halves() -> None:
    for digits in (3, 4):
        got = _rounded(HALVES + SPECIAL, digits)
        assert [repr(v) for v in got] == [repr(round(v, digits)) for v in HALVES + SPECIAL]


@given(st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(0, 30), st.one_of(st.none(), st.floats(0, 99)),
                          st.booleans(), st.integers(0, 4)), min_size=1, max_size=30))
@settings(max_examples=100, deadline=None)
def test_step_rows_equal_to_values(raw: list[tuple[float, float, float | None, bool, int]]) -> None:
    steps = []
    for i, (x, v, ttc, flag, tier) in enumerate(raw):
        state = StateVector(i * 0.05, x, -x / 3, v, 0.1, x + 2.5, 1.0005, -0.5, 0.0, abs(x) / 7)
        steps.append(StepRecord(t=i * 0.05, state=state, ego_speed=v, mode="EMERGENCY" if flag else "AUTOPILOT",
                                tier=tier, decel_cmd=v / 7, ttc=ttc, in_junction=flag, triggered=not flag,
                                path_offset=abs(x) / 11, ped_in_corridor=flag, odometer=None if flag else x,
                                zone_entry=i == 0))
    assert step_rows(steps) == [tuple(s.to_values()) for s in steps]
