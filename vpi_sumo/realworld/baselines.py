"""The supervised baselines of the paper (SVM, BiLSTM, CAPformer: ``vpi_sumo/baselines/``) on JAAD windows,
in two forms. Both read only the window's kinematic log (the adapter's ``TrajectoryBuffer``, through
``adapters.labelled_windows``), never the description, so a window scores the same in JAAD_beh and JAAD_all.

- ``<model>_sim`` (sim -> real transfer): the models ``vpi-sumo train experiments/paper/dataset1.toml --out X``
  saved in ``X/models/``, trained on the simulated Dataset 1 only, applied unchanged. Without a model folder
  (``--sim-models``) these rows are skipped with a note.
- ``<model>_jaad``: trained on the JAAD development split by k-fold cross-validation grouped by video (the
  same folds as the reference predictors: ``ceilings.folds``, StratifiedGroupKFold), every window scored by
  the model of the fold that held its video out. The paper's model sizes and training (``default_config``:
  BiLSTM 2 x 128, CAPformer 4 layers x 8 heads, d 256; Adam 1e-3, batch 16, <= 100 epochs, early stopping
  with patience 10 on a 20 % validation part) are kept. On two CPU cores the networks cannot train on every
  window of every fold in minutes (CAPformer: about 10 ms per window and epoch), and a pedestrian's eleven
  windows overlap by 13 of 16 frames, so each fold trains the BiLSTM and CAPformer on ONE seeded window per
  training pedestrian, at most ``max_train`` of them (``subsample``; this also keeps one pedestrian from
  sitting on both sides of the networks' early-stopping validation split).
  The SVM trains on every training window.

Scores: the SVM's decision value f (its rule: crossing iff f >= 0), the networks' P(crossing) (rule: >= 0.5).
Label 1 = crossing = ``non_yielding``, the positive class of both the project's models and the benchmark.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vpi_sumo.baselines.features import sample_indices
from vpi_sumo.baselines.models import MODEL_NAMES, BaselineModel, make_model, model_class
from vpi_sumo.errors import InputError
from vpi_sumo.realworld.methods import BASELINE_METHODS, DEFAULT_MAX_TRAIN
from vpi_sumo.records import TrajectoryBuffer

#: ``--methods svm`` = both forms of the SVM, and so on
ALIASES: dict[str, tuple[str, ...]] = {m: (f"{m}_sim", f"{m}_jaad") for m in MODEL_NAMES}
#: the networks (their input length and threads have JAAD defaults: ``jaad_model_config``)
SEQUENCE_MODELS: tuple[str, ...] = ("lstm", "capformer")
#: windows scored per call (the SVM's RBF kernel matrix is chunk x support vectors x 12)
PREDICT_CHUNK = 256


def model_of(method: str) -> str:
    """``capformer_jaad`` -> ``capformer``."""
    name, _, form = method.rpartition("_")
    if name not in MODEL_NAMES or form not in ("sim", "jaad"):
        raise InputError(f"unknown baseline method {method!r} (known: {', '.join(BASELINE_METHODS)})")
    return name


@dataclass
class BaselineOutput:
    prediction: np.ndarray  # 1 = crossing
    score: np.ndarray
    seconds: float
    notes: list[str] = field(default_factory=list)
    fit_info: list[dict[str, Any]] = field(default_factory=list)


def predict_scores(model: BaselineModel, buffers: Sequence[TrajectoryBuffer]) -> tuple[np.ndarray, np.ndarray]:
    """(prediction 0/1 by the model's own rule, score) per buffer, in chunks."""
    preds, scores = [], []
    for i in range(0, len(buffers), PREDICT_CHUNK):
        chunk = list(buffers[i:i + PREDICT_CHUNK])
        if model.name == "svm":
            f = np.asarray(model.decision_function(chunk), dtype=float)  # type: ignore[attr-defined]
            preds.append((f >= 0.0).astype(int))
            scores.append(f)
        else:
            p = np.asarray(model.predict_proba(chunk), dtype=float)
            preds.append((p >= 0.5).astype(int))
            scores.append(p)
    if not preds:
        return np.zeros(0, dtype=int), np.zeros(0)
    return np.concatenate(preds), np.concatenate(scores)


def resolve_sim_dir(model_dir: Path) -> Path:
    """The ``models/`` folder itself, or the ``--out`` folder of ``vpi-sumo train`` holding it."""
    if not (model_dir / "metrics.json").is_file() and (model_dir / "models").is_dir():
        return model_dir / "models"
    return model_dir


def load_sim_models(names: Sequence[str], model_dir: Path) -> dict[str, BaselineModel]:
    """The saved Dataset 1 models (``svm.npz`` ...); InputError naming the file if one is missing or bad."""
    base = resolve_sim_dir(model_dir)
    if not base.is_dir():
        raise InputError(f"--sim-models {model_dir}: not a folder (give the models/ folder written by "
                         "'vpi-sumo train experiments/paper/dataset1.toml --out X')")
    out = {}
    for name in names:
        cls = model_class(name)
        out[name] = cls.load(base / cls.file_name())
    return out


def subsample(train_idx: np.ndarray, pedestrians: Sequence[tuple[str, str]], max_n: int, seed: int) -> np.ndarray:
    """ONE seeded window per pedestrian of ``train_idx``, and of those a seeded ``max_n`` if there are more
    pedestrians; ``max_n = 0`` keeps every window.

    One window per pedestrian because a pedestrian's eleven windows overlap by 13 of 16 frames: the networks'
    early stopping splits its validation part off the training windows at random, and with several windows
    of one pedestrian on both sides the validation loss keeps falling with memorisation (training then runs
    all its epochs, and stops on a leaked signal)."""
    train_idx = np.asarray(train_idx, dtype=int)
    if max_n <= 0:
        return train_idx
    rng = np.random.default_rng(seed)
    groups: dict[tuple[str, str], list[int]] = {}
    for i in train_idx:
        groups.setdefault(pedestrians[int(i)], []).append(int(i))
    keys = sorted(groups)
    chosen = [groups[k][int(rng.integers(len(groups[k])))] for k in keys]
    if len(chosen) > max_n:
        chosen = [chosen[j] for j in rng.choice(len(chosen), size=max_n, replace=False)]
    return np.array(sorted(chosen), dtype=int)


def window_steps(buffers: Sequence[TrajectoryBuffer], sequence_dt: float) -> int:
    """How many distinct states of the longest buffer a sequence model sees on its ``sequence_dt`` grid
    (``features.sample_indices``): 6 for the 16-frame window at 30 fps and 0.1 s."""
    n = max((len(b) for b in buffers), default=1)
    dt = buffers[0].dt if buffers else sequence_dt
    return len(np.unique(sample_indices(n, dt, n, sequence_dt)))


def jaad_model_config(name: str, overrides: dict[str, dict[str, Any]] | None,
                      buffers: Sequence[TrajectoryBuffer]) -> dict[str, Any]:
    """The config overrides of a ``<model>_jaad`` model: the user's, and for the networks two defaults of
    their own (docs/realworld.md): ``steps`` = the window's own states (``window_steps``; the paper's 40
    steps are 4 s of simulated history, a JAAD window is 0.5 s, so 34 of 40 inputs would repeat the first
    state), and one training thread, so a fit's numbers do not depend on ``--workers``."""
    cfg = dict((overrides or {}).get(name) or {})
    if name in SEQUENCE_MODELS:
        defaults = model_class(name).default_config()
        cfg.setdefault("steps", window_steps(buffers, float(cfg.get("sequence_dt", defaults["sequence_dt"]))))
        cfg.setdefault("threads", 1)
    return cfg


def check_jaad_configs(names: Sequence[str], overrides: dict[str, dict[str, Any]] | None) -> None:
    """Build each ``<model>_jaad`` model of ``names`` (the networks' nets too) once, before any window is read:
    a bad ``--model-config`` value is an InputError now, not in the first fold's worker."""
    for method in names:
        name = model_of(method)
        model = make_model(name, (overrides or {}).get(name), where=f"model config [{name}]")
        if name in SEQUENCE_MODELS:
            model.build_net()  # type: ignore[attr-defined]


# -- jobs: every fit and every inference of one subset, in this process or spread over worker processes -----
_SHARED: dict[str, Any] = {}  # a worker's copy of the subset's buffers and the simulated models, sent once


def _share(buffers: Sequence[TrajectoryBuffer], models: dict[str, BaselineModel]) -> None:
    _SHARED.update(buffers=buffers, models=models)


def _fit_fold(name: str, config: dict[str, Any], chosen: np.ndarray, y_tr: np.ndarray,
              test: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    buffers = _SHARED["buffers"]
    model = make_model(name, config, where=f"model config [{name}]")
    t1 = time.perf_counter()
    info = dict(model.fit([buffers[i] for i in chosen], y_tr))
    p, s = predict_scores(model, [buffers[i] for i in test])
    info["seconds_total"] = round(time.perf_counter() - t1, 2)
    return p, s, info


def _score_sim(name: str, idx: list[int]) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    t1 = time.perf_counter()
    p, s = predict_scores(_SHARED["models"][name], [_SHARED["buffers"][i] for i in idx])
    return p, s, {"seconds_total": round(time.perf_counter() - t1, 2)}


#: rough relative cost of a job, to start the longest first
_COST = {"capformer": 3, "lstm": 2, "svm": 1}


def run_jobs(jobs: Sequence[tuple[Any, Callable[..., Any], tuple]], buffers: Sequence[TrajectoryBuffer],
             models: dict[str, BaselineModel] | None = None, workers: int = 1) -> Iterator[tuple[Any, Any]]:
    """``(key, fn(*args))`` for each ``(key, fn, args)`` job, as they finish. With ``workers`` > 1 the jobs run
    in that many spawned processes (torch and OpenMP threads do not survive a fork), which receive
    ``buffers`` and ``models`` once; a job's error is raised here."""
    if workers <= 1 or len(jobs) <= 1:
        _share(buffers, models or {})
        try:
            for key, fn, args in jobs:
                yield key, fn(*args)
        finally:
            _SHARED.clear()
        return
    import multiprocessing as mp  # noqa: PLC0415
    from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: PLC0415

    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=mp.get_context("spawn"),
                             initializer=_share, initargs=(list(buffers), models or {})) as pool:
        futures = {pool.submit(fn, *args): key for key, fn, args in jobs}
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        except BaseException:
            for future in futures:
                future.cancel()
            raise


def sim_jobs(names: Sequence[str], keys: Sequence[str], cache: dict[str, dict[str, tuple[int, float]]],
             pieces: int = 1) -> list[tuple[Any, Callable[..., Any], tuple]]:
    """Inference jobs of the Dataset 1 models: the windows not yet in ``cache`` (method -> key -> (prediction,
    score): a window already scored in another subset is not scored again), in ``pieces`` parts."""
    jobs: list[tuple[Any, Callable[..., Any], tuple]] = []
    for method in names:
        seen = cache.setdefault(method, {})
        todo = [i for i, k in enumerate(keys) if k not in seen]
        size = max(1, math.ceil(len(todo) / max(1, pieces)))
        for j in range(0, len(todo), size):
            jobs.append(((method, j), _score_sim, (model_of(method), todo[j:j + size])))
    return jobs


def cv_jobs(names: Sequence[str], buffers: Sequence[TrajectoryBuffer], y: np.ndarray,
            pedestrians: Sequence[tuple[str, str]], splits: Sequence[tuple[np.ndarray, np.ndarray]],
            overrides: dict[str, dict[str, Any]] | None, max_train: int, seed: int
            ) -> tuple[list[tuple[Any, Callable[..., Any], tuple]], dict[tuple[str, int], tuple]]:
    """Fit jobs of the ``<model>_jaad`` methods, one per (method, fold), and the plan of every fold,
    ``(method, fold) -> (chosen, test, training windows available, class)``: ``class`` is None when the fold is
    fitted, else the one class its training windows hold (no fit: that class is predicted)."""
    jobs: list[tuple[Any, Callable[..., Any], tuple]] = []
    plan: dict[tuple[str, int], tuple] = {}
    for method in names:
        name = model_of(method)
        config = jaad_model_config(name, overrides, buffers)
        for k, (train, test) in enumerate(splits):
            chosen = subsample(train, pedestrians, 0 if name == "svm" else max_train, seed + k)
            y_tr = y[chosen]
            one_class = min(int((y_tr == 0).sum()), int((y_tr == 1).sum())) < 2
            cls = (int(round(float(np.mean(y_tr)))) if len(y_tr) else 0) if one_class else None
            plan[(method, k)] = (chosen, np.asarray(test), len(train), cls)
            if not one_class:
                jobs.append(((method, k), _fit_fold, (name, config, chosen, y_tr, np.asarray(test))))
    jobs.sort(key=lambda job: -_COST.get(job[2][0], 0))  # stable: the longest kinds first, folds in order
    return jobs, plan


def run_baselines(sim_names: Sequence[str], models: dict[str, BaselineModel], jaad_names: Sequence[str],
                  buffers: Sequence[TrajectoryBuffer], keys: Sequence[str], y: np.ndarray,
                  pedestrians: Sequence[tuple[str, str]], splits: Sequence[tuple[np.ndarray, np.ndarray]],
                  cache: dict[str, dict[str, tuple[int, float]]], *,
                  overrides: dict[str, dict[str, Any]] | None = None, max_train: int = DEFAULT_MAX_TRAIN,
                  seed: int = 0, workers: int = 1, progress: Callable[[str], None] = lambda _m: None
                  ) -> dict[str, BaselineOutput]:
    """Both forms of the baselines on one subset's windows, every fit and inference one job (``run_jobs``).
    A method's ``seconds`` are the summed seconds of its jobs (they may run side by side)."""
    t0 = time.perf_counter()
    fit, plan = cv_jobs(jaad_names, buffers, y, pedestrians, splits, overrides, max_train, seed)
    sim = sim_jobs(sim_names, keys, cache, pieces=workers)
    sim_idx = {key: args[1] for key, _fn, args in sim}
    jobs = fit + sim
    results: dict[Any, Any] = {}
    for key, res in run_jobs(jobs, buffers, models if sim_names else None, workers):
        results[key] = res
        if key[0] in jaad_names:
            method, k = key
            progress(f"  {method} fold {k + 1}/{len(splits)}: {len(plan[key][0])} training windows, "
                     f"{res[2]['seconds_total']:.1f} s")
    wall = time.perf_counter() - t0
    out: dict[str, BaselineOutput] = {}
    for method in sim_names:
        seen = cache.setdefault(method, {})
        parts = sorted(k for k in results if k[0] == method)
        seconds = 0.0
        for key in parts:  # (method, first position): in order
            p, s, info = results[key]
            for j, i in enumerate(sim_idx[key]):
                seen[keys[i]] = (int(p[j]), float(s[j]))
            seconds += info["seconds_total"]
        model = models[model_of(method)]
        out[method] = BaselineOutput(prediction=np.array([seen[k][0] for k in keys], dtype=int),
                                     score=np.array([seen[k][1] for k in keys], dtype=float),
                                     seconds=seconds,
                                     notes=[f"trained on simulated Dataset 1: "
                                            f"{model.fit_info.get('n_train', '?')} scenarios"])
    for method in jaad_names:
        pred = np.zeros(len(y), dtype=int)
        score = np.full(len(y), math.nan)
        notes, infos = [], []
        seconds = 0.0
        for k in range(len(splits)):
            chosen, test, n_available, cls = plan[(method, k)]
            if cls is not None:
                pred[test], score[test] = cls, float(cls)
                notes.append(f"fold {k + 1}: training windows of one class only -> always {cls}")
                continue
            p, s, info = results[(method, k)]
            pred[test], score[test] = p, s
            info.update(fold=k + 1, n_train_windows=len(chosen), n_train_available=n_available,
                        n_test=len(test))
            seconds += info["seconds_total"]
            infos.append({key: (round(v, 4) if isinstance(v, float) else v) for key, v in info.items()})
            notes.append(f"fold {k + 1}: trained on {len(chosen)} of {n_available} windows, "
                         f"{info.get('epochs_run', '-')} epochs, {info['seconds_total']:.1f} s")
        out[method] = BaselineOutput(pred, score, seconds, notes, infos)
    progress(f"  baselines: {len(jobs)} jobs on {max(1, workers)} worker(s) in {wall:.1f} s")
    return out
