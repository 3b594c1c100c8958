from __future__ import annotations

import pytest

from vpi_sumo.evaluation.ttc import min_ttc, ttc, ttc_series


def test_ttc_eq11_hand_cases() -> None:
    assert ttc(10.0, -5.0) == pytest.approx(2.0)
    assert ttc(3.0, -0.5) == pytest.approx(6.0)
    assert ttc(10.0, 0.0) is None
    assert ttc(10.0, 1.0) is None
    assert ttc(0.0, -2.0) == 0.0


def test_series_backward_difference() -> None:
    # closing at 10 m/s, then holding, then opening
    d = [20.0, 19.5, 19.0, 19.0, 19.2]
    s = ttc_series(d, 0.05)
    assert s[0] is None
    assert s[1] == pytest.approx(19.5 / 10.0)
    assert s[2] == pytest.approx(19.0 / 10.0)
    assert s[3] is None and s[4] is None
    assert min_ttc(s) == pytest.approx(1.9)


def test_series_mask_and_min() -> None:
    d = [20.0, 19.5, 19.0, 18.5]
    s = ttc_series(d, 0.05, mask=[True, False, True, False])
    assert s[1] is None and s[3] is None
    assert s[2] == pytest.approx(1.9)
    assert min_ttc([None, None]) is None
    assert min_ttc([]) is None
    assert ttc_series([], 0.05) == []
    assert ttc_series([5.0], 0.05) == [None]


def test_series_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError):
        ttc_series([1.0, 0.5], 0.0)
    with pytest.raises(ValueError):
        ttc_series([1.0, 0.5], 0.05, mask=[True])
