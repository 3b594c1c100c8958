"""Speed of the baselines: training time on the 78 training scenarios and inference time per decision.

Targets (issue 5): all three trainings together within 120 s on 2 CPU cores; a decision well inside one
20 Hz simulation step (50 ms). Both are printed as ratios against those budgets, next to the time of the
feature extraction alone, measured in the same run as the baseline cost of any model.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from vpi_sumo.baselines.features import aggregate_features, sequence_features
from vpi_sumo.baselines.models import model_class
from vpi_sumo.baselines.protocol import Labelled, intent_scores, strata_of, stratified_split, with_buffers
from vpi_sumo.baselines.train import model_factory

TRAIN_BUDGET_S = 120.0
STEP_BUDGET_S = 0.05


def _per_call(fn: Any, items: Sequence[Any], repeats: int) -> float:
    """Median over ``items`` of the mean time of ``repeats`` calls of ``fn(item)``."""
    times = []
    for item in items:
        start = time.perf_counter()
        for _ in range(repeats):
            fn(item)
        times.append((time.perf_counter() - start) / repeats)
    return statistics.median(times)


def run_benchmark(samples: Sequence[Labelled], names: Sequence[str], overrides: dict[str, dict[str, Any]],
                  seed: int, repeats: int = 5) -> dict[str, Any]:
    strata = strata_of(samples)
    train_idx, test_idx = stratified_split(strata, round(0.3 * len(samples)), seed)
    train, test = with_buffers(samples, train_idx), with_buffers(samples, test_idx)
    y_train = np.array([int(s.intent == "non_yielding") for s in train])
    y_test = np.array([int(s.intent == "non_yielding") for s in test])
    buffers = [s.buffer for s in test]
    lengths = [len(s.buffer) for s in train]
    make = model_factory(overrides)
    result: dict[str, Any] = {
        "n_train": len(train), "n_test": len(test),
        "buffer_states": {"min": min(lengths), "median": float(np.median(lengths)), "max": max(lengths)},
        "features_s": {"aggregate": _per_call(aggregate_features, buffers, repeats),
                       "sequence": _per_call(sequence_features, buffers, repeats)},
        "models": {},
    }
    for name in names:
        model = make(name)
        start = time.perf_counter()
        model.fit([s.buffer for s in train], y_train)
        train_s = time.perf_counter() - start
        infer_s = _per_call(lambda b, m=model: m.predict([b]), buffers, repeats)
        acc = intent_scores(y_test, model.predict(buffers))["accuracy"]
        result["models"][name] = {"label": model_class(name).label, "train_s": train_s,
                                  "epochs_run": model.fit_info.get("epochs_run"), "infer_s": infer_s,
                                  "test_accuracy": acc}
    result["train_total_s"] = sum(m["train_s"] for m in result["models"].values())
    return result


def format_benchmark(r: dict[str, Any], source: str) -> str:
    feats = r["features_s"]
    lines = [
        f"baselines benchmark on {source}: train {r['n_train']}, test {r['n_test']}; buffer states "
        f"min {r['buffer_states']['min']} / median {r['buffer_states']['median']:.0f} / "
        f"max {r['buffer_states']['max']}",
        f"feature extraction per decision: aggregate {1e3 * feats['aggregate']:.2f} ms, "
        f"sequence {1e3 * feats['sequence']:.2f} ms",
        f"{'model':<10} {'train s':>8} {'epochs':>6} {'infer ms':>9} {'x features':>10} {'x 50ms step':>11}"
        f" {'test acc':>8}",
    ]
    for name, m in r["models"].items():
        base = feats["aggregate"] if name == "svm" else feats["sequence"]
        epochs = "-" if m["epochs_run"] is None else str(m["epochs_run"])
        acc = "-" if m["test_accuracy"] is None else f"{100 * m['test_accuracy']:.1f}%"
        lines.append(f"{m['label']:<10} {m['train_s']:8.2f} {epochs:>6} {1e3 * m['infer_s']:9.2f}"
                     f" {m['infer_s'] / base:10.1f} {m['infer_s'] / STEP_BUDGET_S:11.3f} {acc:>8}")
    total = r["train_total_s"]
    lines.append(f"total training {total:.1f} s = {total / TRAIN_BUDGET_S:.2f} x the "
                 f"{TRAIN_BUDGET_S:.0f} s budget")
    return "\n".join(lines)
