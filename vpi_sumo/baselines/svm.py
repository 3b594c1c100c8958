"""The SVM baseline: RBF kernel (gamma = 0.1, C = 1.0) on the 12 standardised aggregate features (Table 3).

scikit-learn trains it; the saved file keeps only the standardisation, the support vectors, their dual
coefficients and the intercept, and inference evaluates the RBF decision function with numpy:
f(x) = sum_i a_i exp(-gamma |s_i - z(x)|^2) + b, non-yielding iff f >= 0 (the SVM's own rule).
P(non-yielding) = sigmoid(A f + B) is a Platt reading of f (A, B fitted on out-of-fold decision values of
the training set), reported in the decision text; near f = 0 it may sit on the other side of 0.5.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vpi_sumo.baselines import deps
from vpi_sumo.baselines.features import AGGREGATE_FEATURES, aggregate_features, describe_features
from vpi_sumo.baselines.models import BaselineModel, check_training_set
from vpi_sumo.baselines.protocol import stratified_folds
from vpi_sumo.baselines.store import load_model_file, require_arrays, save_model_file
from vpi_sumo.errors import InputError
from vpi_sumo.records import TrajectoryBuffer


def platt_fit(f: np.ndarray, y: np.ndarray, iterations: int = 100) -> tuple[float, float]:
    """(A, B) of P(y=1 | f) = sigmoid(A f + B) by Newton's method on Platt's smoothed targets (Platt 1999)."""
    n1 = float(y.sum())
    n0 = float(len(y) - n1)
    target = np.where(y == 1, (n1 + 1.0) / (n1 + 2.0), 1.0 / (n0 + 2.0))
    a, b = 0.0, float(np.log((n1 + 1.0) / (n0 + 1.0)))
    for _ in range(iterations):
        p = 1.0 / (1.0 + np.exp(-(a * f + b)))
        grad = np.array([np.sum((p - target) * f), np.sum(p - target)])
        w = p * (1.0 - p)
        hess = np.array([[np.sum(w * f * f) + 1e-9, np.sum(w * f)], [np.sum(w * f), np.sum(w) + 1e-9]])
        step = np.linalg.solve(hess, grad)
        a, b = a - float(step[0]), b - float(step[1])
        if np.max(np.abs(step)) < 1e-10:
            break
    return a, b


def sigmoid(z: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-z))


class SvmModel(BaselineModel):
    name = "svm"
    label = "SVM"

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__(config)
        self.mean: np.ndarray | None = None
        self.scale: np.ndarray | None = None
        self.support: np.ndarray | None = None
        self.dual: np.ndarray | None = None
        self.intercept = 0.0
        self.platt = (1.0, 0.0)

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {"gamma": 0.1, "C": 1.0, "platt_folds": 3, "seed": 0}

    # -- training --------------------------------------------------------------------------------------
    def _fit_svc(self, x: np.ndarray, y: np.ndarray) -> Any:
        svm = deps.sklearn_svm()
        return svm.SVC(kernel="rbf", gamma=float(self.config["gamma"]), C=float(self.config["C"])).fit(x, y)

    def fit(self, buffers: Sequence[TrajectoryBuffer], labels: np.ndarray) -> dict[str, Any]:
        y = check_training_set(buffers, labels)
        start = time.perf_counter()
        x = np.stack([aggregate_features(b) for b in buffers])
        self.mean = x.mean(axis=0)
        std = x.std(axis=0)
        self.scale = np.where(std > 1e-9, std, 1.0)
        z = (x - self.mean) / self.scale
        svc = self._fit_svc(z, y)
        # dual_coef_ is signed so that f > 0 means classes_[1]; classes_ is sorted, so that is label 1
        self.support = np.asarray(svc.support_vectors_, dtype=np.float64)
        self.dual = np.asarray(svc.dual_coef_[0], dtype=np.float64)
        self.intercept = float(svc.intercept_[0])
        folds = min(int(self.config["platt_folds"]), int(min((y == 0).sum(), (y == 1).sum())))
        out_of_fold = np.zeros(len(y))
        for held in stratified_folds(y.tolist(), folds, seed=int(self.config["seed"])):
            mask = np.zeros(len(y), dtype=bool)
            mask[held] = True
            if len(set(y[~mask].tolist())) < 2:
                out_of_fold[mask] = self._decision_z(z[mask])
                continue
            out_of_fold[mask] = self._fit_svc(z[~mask], y[~mask]).decision_function(z[mask])
        self.platt = platt_fit(out_of_fold, y)
        self.fit_info = {"seconds": time.perf_counter() - start, "n_train": len(y),
                         "support_vectors": int(len(self.support))}
        return self.fit_info

    # -- inference -------------------------------------------------------------------------------------
    def _decision_z(self, z: np.ndarray) -> np.ndarray:
        assert self.support is not None and self.dual is not None
        sq = ((z[:, None, :] - self.support[None, :, :]) ** 2).sum(axis=2)
        return np.exp(-float(self.config["gamma"]) * sq) @ self.dual + self.intercept

    def decision_function(self, buffers: Sequence[TrajectoryBuffer]) -> np.ndarray:
        if self.support is None:
            raise RuntimeError("SvmModel used before fit() or load()")
        x = np.stack([aggregate_features(b) for b in buffers])
        return self._decision_z((x - self.mean) / self.scale)

    def predict_proba(self, buffers: Sequence[TrajectoryBuffer]) -> np.ndarray:
        a, b = self.platt
        return sigmoid(a * self.decision_function(buffers) + b)

    def predict(self, buffers: Sequence[TrajectoryBuffer]) -> np.ndarray:
        return (self.decision_function(buffers) >= 0.0).astype(int)

    def explain(self, buffer: TrajectoryBuffer) -> tuple[str, float]:
        f = float(self.decision_function([buffer])[0])
        p = float(sigmoid(np.array(self.platt[0] * f + self.platt[1])))
        feats = describe_features(AGGREGATE_FEATURES, aggregate_features(buffer))
        text = (f"SVM (RBF, gamma={self.config['gamma']}, C={self.config['C']}) on 12 aggregate features over "
                f"{len(buffer)} states ({len(buffer) * buffer.dt:.1f} s): {feats}; decision value f={f:+.3f}")
        return text, p

    # -- files -----------------------------------------------------------------------------------------
    def save(self, path: Path) -> None:
        if self.support is None:
            raise RuntimeError("SvmModel.save() before fit()")
        meta = {"kind": self.name, "features": list(AGGREGATE_FEATURES), "config": self.config,
                "fit_info": self.fit_info}
        save_model_file(path, meta, {
            "mean": self.mean, "scale": self.scale, "support": self.support, "dual": self.dual,
            "intercept": np.array([self.intercept]), "platt": np.array(self.platt),
        })

    @classmethod
    def load(cls, path: Path) -> SvmModel:
        meta, arrays = load_model_file(path, cls.name, AGGREGATE_FEATURES)
        n = len(AGGREGATE_FEATURES)
        require_arrays(path, arrays, {"mean": (n,), "scale": (n,), "support": (-1, n), "dual": (-1,),
                                      "intercept": (1,), "platt": (2,)})
        if arrays["support"].shape[0] != arrays["dual"].shape[0]:
            raise InputError(f"{path}: support vectors and dual coefficients differ in number")
        model = cls(dict(cls.default_config(), **meta.get("config", {})))
        model.mean, model.scale = arrays["mean"], arrays["scale"]
        model.support, model.dual = arrays["support"], arrays["dual"]
        model.intercept = float(arrays["intercept"][0])
        model.platt = (float(arrays["platt"][0]), float(arrays["platt"][1]))
        model.fit_info = meta.get("fit_info", {})
        return model

