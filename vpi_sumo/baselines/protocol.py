"""The supervised protocol (paper Sec. 4.2): a 70/30 split of Dataset 1 stratified by age group and intent
(112 -> 78 train / 34 test), test-set scores, and 5-fold cross-validation over all 112 as a steadier figure.

Pure Python / numpy: splits and scores are tested without SUMO, torch or scikit-learn.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from vpi_sumo.records import AgeGroup, Ambiguity, Intent, TrajectoryBuffer

TEST_FRACTION = 0.3


class Labelled(Protocol):
    """What the protocol reads of a scenario (``vpi_sumo.experiments.buffers.LabelledBuffer`` fits)."""

    scenario_id: str
    intent: Intent
    age_group: AgeGroup
    ambiguity: Ambiguity
    buffer: TrajectoryBuffer | None


def _strata_members(strata: Sequence[Hashable], seed: int) -> list[list[int]]:
    """Indices grouped by stratum (strata in sorted order), each group shuffled by ``seed``."""
    rng = np.random.default_rng(seed)
    keys = sorted(set(strata), key=repr)
    groups = []
    for key in keys:
        members = [i for i, s in enumerate(strata) if s == key]
        groups.append([members[j] for j in rng.permutation(len(members))])
    return groups


def stratified_split(strata: Sequence[Hashable], test_size: int, seed: int) -> tuple[list[int], list[int]]:
    """(train, test) index lists with exactly ``test_size`` test items, each stratum in proportion.

    Quotas are n_s * test_size / N rounded down, the remainder going to the strata with the largest
    fractional parts (largest-remainder rounding), so 112 scenarios in 6 (age x intent) strata give 34.
    """
    n = len(strata)
    if not 0 <= test_size <= n:
        raise ValueError(f"test_size {test_size} outside 0..{n}")
    groups = _strata_members(strata, seed)
    exact = [len(g) * test_size / n for g in groups] if n else []
    quota = [math.floor(e) for e in exact]
    order = sorted(range(len(groups)), key=lambda i: (-(exact[i] - quota[i]), i))
    for i in order[: test_size - sum(quota)]:
        quota[i] += 1
    test = sorted(i for g, q in zip(groups, quota, strict=True) for i in g[:q])
    chosen = set(test)
    return [i for i in range(n) if i not in chosen], test


def stratified_folds(strata: Sequence[Hashable], k: int, seed: int) -> list[list[int]]:
    """``k`` disjoint folds covering every index, each stratum dealt round-robin across the folds."""
    if k < 2:
        raise ValueError("need at least 2 folds")
    folds: list[list[int]] = [[] for _ in range(k)]
    position = 0
    for group in _strata_members(strata, seed):
        for i in group:
            folds[position % k].append(i)
            position += 1
    return [sorted(f) for f in folds]


def intent_scores(y_true: Sequence[int], y_pred: Sequence[int]) -> dict[str, Any]:
    """Accuracy, recall on non-yielding (label 1), FNR = FN / (TP + FN) and false-alarm rate FP / (FP + TN).

    A rate whose denominator is empty is None, not 0.
    """
    t = np.asarray(y_true, dtype=int)
    p = np.asarray(y_pred, dtype=int)
    tp = int(((t == 1) & (p == 1)).sum())
    fn = int(((t == 1) & (p == 0)).sum())
    fp = int(((t == 0) & (p == 1)).sum())
    tn = int(((t == 0) & (p == 0)).sum())

    def rate(num: int, den: int) -> float | None:
        return num / den if den else None

    return {"n": len(t), "accuracy": rate(tp + tn, len(t)), "recall_non_yielding": rate(tp, tp + fn),
            "fnr": rate(fn, tp + fn), "false_alarm_rate": rate(fp, fp + tn),
            "tp": tp, "fn": fn, "fp": fp, "tn": tn}


def strata_of(samples: Sequence[Labelled]) -> list[tuple[str, str]]:
    return [(s.age_group, s.intent) for s in samples]


@dataclass
class ModelReport:
    """One model's figures: the held-out test split and the cross-validation."""

    name: str
    train_seconds: float
    fit_info: dict[str, Any]
    test: dict[str, Any]
    test_by_ambiguity: dict[str, dict[str, Any]]
    test_by_age: dict[str, dict[str, Any]]
    cv_folds: list[dict[str, Any]] = field(default_factory=list)
    cv_pooled: dict[str, Any] | None = None

    def cv_summary(self) -> dict[str, float | None]:
        accs = [f["accuracy"] for f in self.cv_folds if f["accuracy"] is not None]
        if not accs:
            return {"accuracy_mean": None, "accuracy_std": None}
        return {"accuracy_mean": float(np.mean(accs)), "accuracy_std": float(np.std(accs))}

    def to_json(self) -> dict[str, Any]:
        return {"train_seconds": self.train_seconds, "fit_info": self.fit_info, "test": self.test,
                "test_by_ambiguity": self.test_by_ambiguity, "test_by_age": self.test_by_age,
                "cv_folds": self.cv_folds, "cv_pooled": self.cv_pooled, "cv": self.cv_summary()}


def with_buffers(samples: Sequence[Labelled], idx: Sequence[int]) -> list[Labelled]:
    """The samples at ``idx`` whose trigger fired (a scenario without a buffer never reaches a reasoner)."""
    return [samples[i] for i in idx if samples[i].buffer is not None]


def _labels(samples: Sequence[Labelled]) -> np.ndarray:
    return np.array([1 if s.intent == "non_yielding" else 0 for s in samples], dtype=int)


def evaluate(model: Any, samples: Sequence[Labelled]) -> tuple[dict[str, Any], dict[str, dict], dict[str, dict]]:
    """Scores of a fitted model on ``samples`` (all with buffers): overall, by ambiguity, by age group."""
    if not samples:
        empty = intent_scores([], [])
        return empty, {}, {}
    y = _labels(samples)
    pred = model.predict([s.buffer for s in samples])
    overall = intent_scores(y, pred)
    by_amb = {a: intent_scores(y[m], pred[m]) for a in sorted({s.ambiguity for s in samples})
              for m in [np.array([s.ambiguity == a for s in samples])]}
    by_age = {g: intent_scores(y[m], pred[m]) for g in sorted({s.age_group for s in samples})
              for m in [np.array([s.age_group == g for s in samples])]}
    return overall, by_amb, by_age


def run_protocol(samples: Sequence[Labelled], make: Callable[[str], Any], names: Sequence[str], seed: int,
                 cv_folds: int = 5, log: Callable[[str], None] = lambda _msg: None
                 ) -> tuple[dict[str, Any], dict[str, Any], dict[str, ModelReport]]:
    """Split, train each model on the train part, score it on the test part, then cross-validate.

    ``make(name)`` returns a fresh untrained model. Returns (the split record, the fitted models keyed by
    name, the reports keyed by name).
    """
    n = len(samples)
    strata = strata_of(samples)
    train_idx, test_idx = stratified_split(strata, round(TEST_FRACTION * n), seed)
    train, test = with_buffers(samples, train_idx), with_buffers(samples, test_idx)
    split = {
        "seed": seed, "n_scenarios": n, "train": [samples[i].scenario_id for i in train_idx],
        "test": [samples[i].scenario_id for i in test_idx],
        "train_without_buffer": [samples[i].scenario_id for i in train_idx if samples[i].buffer is None],
        "test_without_buffer": [samples[i].scenario_id for i in test_idx if samples[i].buffer is None],
    }
    models: dict[str, Any] = {}
    reports: dict[str, ModelReport] = {}
    folds = stratified_folds(strata, cv_folds, seed) if cv_folds >= 2 else []
    for name in names:
        log(f"training {name} on {len(train)} scenarios")
        model = make(name)
        start = time.perf_counter()
        model.fit([s.buffer for s in train], _labels(train))
        seconds = time.perf_counter() - start
        overall, by_amb, by_age = evaluate(model, test)
        report = ModelReport(name, seconds, dict(model.fit_info), overall, by_amb, by_age)
        pooled_true: list[int] = []
        pooled_pred: list[int] = []
        for k, held in enumerate(folds):
            held_set = set(held)
            fold_train = with_buffers(samples, [i for i in range(n) if i not in held_set])
            fold_test = with_buffers(samples, held)
            log(f"  {name} cross-validation fold {k + 1}/{len(folds)}")
            fold_model = make(name)
            fold_model.fit([s.buffer for s in fold_train], _labels(fold_train))
            scores, _, _ = evaluate(fold_model, fold_test)
            report.cv_folds.append(scores)
            if fold_test:
                pooled_true.extend(_labels(fold_test).tolist())
                pooled_pred.extend(fold_model.predict([s.buffer for s in fold_test]).tolist())
        if folds:
            report.cv_pooled = intent_scores(pooled_true, pooled_pred)
        models[name] = model
        reports[name] = report
    return split, models, reports


def format_table(reports: dict[str, ModelReport], labels: dict[str, str] | None = None) -> str:
    """A plain-text table: test accuracy / recall(NY) / FNR / false alarms, CV accuracy, training time."""

    def pct(v: float | None) -> str:
        return "   -  " if v is None else f"{100 * v:5.1f}%"

    lines = [f"{'model':<10} {'n':>3} {'acc':>7} {'rec NY':>7} {'FNR':>7} {'FAR':>7}   {'CV acc (mean+-std)':<20}"
             f" {'train s':>8}"]
    for name, r in reports.items():
        cv = r.cv_summary()
        cv_text = "-" if cv["accuracy_mean"] is None else \
            f"{100 * cv['accuracy_mean']:5.1f}% +- {100 * cv['accuracy_std']:4.1f}"
        label = (labels or {}).get(name, name)
        t = r.test
        lines.append(f"{label:<10} {t['n']:>3} {pct(t['accuracy']):>7} {pct(t['recall_non_yielding']):>7}"
                     f" {pct(r.test['fnr']):>7} {pct(r.test['false_alarm_rate']):>7}   {cv_text:<20}"
                     f" {r.train_seconds:8.1f}")
    return "\n".join(lines)
