"""The 70/30 stratified split, the cross-validation folds and the intent scores."""

from __future__ import annotations

from collections import Counter

import pytest

from vpi_sumo.baselines.protocol import intent_scores, stratified_folds, stratified_split
from vpi_sumo.records import AGE_GROUPS, INTENTS


def dataset1_strata() -> list[tuple[str, str]]:
    """112 (age, intent) labels in uneven strata, as a scenario generator might produce them."""
    sizes = {("child", "yielding"): 20, ("child", "non_yielding"): 17, ("adult", "yielding"): 21,
             ("adult", "non_yielding"): 18, ("senior", "yielding"): 19, ("senior", "non_yielding"): 17}
    assert sum(sizes.values()) == 112
    return [key for key, n in sizes.items() for _ in range(n)]


def test_split_of_112_is_78_34_and_proportional():
    strata = dataset1_strata()
    train, test = stratified_split(strata, 34, seed=7)
    assert len(train) == 78 and len(test) == 34
    assert set(train).isdisjoint(test) and sorted(train + test) == list(range(112))
    counts, test_counts = Counter(strata), Counter(strata[i] for i in test)
    for key, n in counts.items():
        assert abs(test_counts[key] - n * 34 / 112) < 1.0
    assert set(test_counts) == {(a, i) for a in AGE_GROUPS for i in INTENTS}


def test_split_is_fixed_by_its_seed():
    strata = dataset1_strata()
    assert stratified_split(strata, 34, seed=7) == stratified_split(strata, 34, seed=7)
    assert stratified_split(strata, 34, seed=7)[1] != stratified_split(strata, 34, seed=8)[1]


def test_split_edges():
    assert stratified_split(["a"] * 5, 0, seed=0) == ([0, 1, 2, 3, 4], [])
    assert stratified_split(["a", "b"], 2, seed=0)[1] == [0, 1]
    with pytest.raises(ValueError):
        stratified_split(["a"], 2, seed=0)


def test_folds_partition_and_balance():
    strata = dataset1_strata()
    folds = stratified_folds(strata, 5, seed=1)
    assert sorted(i for f in folds for i in f) == list(range(112))
    assert max(map(len, folds)) - min(map(len, folds)) <= 1
    for key, n in Counter(strata).items():
        per_fold = [sum(1 for i in f if strata[i] == key) for f in folds]
        assert max(per_fold) - min(per_fold) <= 1 and sum(per_fold) == n
    with pytest.raises(ValueError):
        stratified_folds(strata, 1, seed=0)


def test_intent_scores_known_confusion():
    # 6 non-yielding: 5 caught, 1 missed; 4 yielding: 1 false alarm
    y_true = [1, 1, 1, 1, 1, 1, 0, 0, 0, 0]
    y_pred = [1, 1, 1, 1, 1, 0, 1, 0, 0, 0]
    s = intent_scores(y_true, y_pred)
    assert (s["tp"], s["fn"], s["fp"], s["tn"]) == (5, 1, 1, 3)
    assert s["accuracy"] == pytest.approx(0.8)
    assert s["recall_non_yielding"] == pytest.approx(5 / 6)
    assert s["fnr"] == pytest.approx(1 / 6)
    assert s["false_alarm_rate"] == pytest.approx(0.25)


def test_intent_scores_empty_denominators_are_none():
    s = intent_scores([0, 0], [0, 1])
    assert s["recall_non_yielding"] is None and s["fnr"] is None and s["false_alarm_rate"] == 0.5
    assert intent_scores([], [])["accuracy"] is None
