"""The JAAD benchmark run: the project's reasoners, UNCHANGED, on JAAD windows through the adapters, beside
a majority-class predictor and two one-rule references; per-window predictions and a summary with intervals.

Per window: the kinematic log (``adapters.KinematicAdapter``, the 16-frame observation or, with
``history="track"``, the track from its start up to the window's end) and the annotation describer's text
(``adapters.AnnotationDescriber``) become one ``ReasonerInput``; every reasoner decides once, at the window's
last frame. The rule-based reasoner is the rule's state at that instant (it has no later steps here, unlike
the closed loop, where its braking controller watches the rule until the end of the episode).

The supervised baselines (``baselines.py``: SVM, BiLSTM, CAPformer) run in two forms: ``<model>_sim``, the
models trained on the simulated Dataset 1 (``RunSettings.sim_models``; skipped with a note when not given), and
``<model>_jaad``, trained on the development split by the same video-grouped folds as the reference predictors.

Outputs (``write_outputs``): ``samples.csv`` (one row per method x subset x window) and ``summary.csv`` (per
method x subset x age group, and "all"), plus ``run.json`` (settings, counts, timings).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vpi_sumo.errors import InputError
from vpi_sumo.realworld.adapters import (
    CUE_SETS,
    AdapterConfig,
    AnnotationDescriber,
    CueSet,
    History,
    KinematicAdapter,
    labelled_windows,
)
from vpi_sumo.realworld.baselines import ALIASES, load_sim_models, model_of, run_baselines
from vpi_sumo.realworld.ceilings import folds, kinematic_features, run_ceilings, tag_features
from vpi_sumo.realworld.methods import (
    CEILINGS,
    DEFAULT_MAX_TRAIN,
    JAAD_METHODS,
    METHODS,
    REASONER_METHODS,
    SIM_METHODS,
)
from vpi_sumo.realworld.protocol import ProtocolConfig, Sample, Subset
from vpi_sumo.realworld.stats import scores
from vpi_sumo.reasoning.base import EpisodeContext, ReasonerInput
from vpi_sumo.reasoning.kinematics import kinematic_evidence
from vpi_sumo.registry import REASONERS, make

AGE_ROWS: tuple[str, ...] = ("all", "child", "adult", "senior", "unknown")
SAMPLE_COLUMNS: tuple[str, ...] = (
    "method", "subset", "video", "pedestrian", "frame", "tte", "age_group", "jaad_age", "truth", "prediction",
    "score", "fallback", "fallback_reason", "kind", "event_source",
)


@dataclass
class RunSettings:
    methods: tuple[str, ...] = METHODS
    subsets: tuple[Subset, ...] = ("beh", "all")
    history: History = "window"
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    adapter: AdapterConfig = field(default_factory=AdapterConfig)
    backend: str = "builtin"
    #: per reasoner: option overrides (e.g. from an experiment TOML's [methods.<m>.options] + [servers.reasoning])
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    cv_folds: int = 5
    seed: int = 0
    #: describer cue set per subset: "auto" = full tags on JAAD_beh, the tags every track has on JAAD_all
    describer_cues: str = "auto"
    #: the models/ folder of ``vpi-sumo train`` on Dataset 1 (the ``<model>_sim`` rows); None = skip them
    sim_models: str | None = None
    #: per baseline model: config overrides of the ``<model>_jaad`` models (e.g. tiny sizes in tests)
    model_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: training windows per fold of the ``<model>_jaad`` networks (0 = all; the SVM always takes all)
    baseline_max_train: int = DEFAULT_MAX_TRAIN
    #: processes for the baselines' fits and inference (their numbers do not depend on it)
    workers: int = 1

    def cues_for(self, subset: Subset) -> CueSet:
        if self.describer_cues == "auto":
            return "full" if subset == "beh" else "shared"
        if self.describer_cues not in CUE_SETS:
            raise InputError(f"describer cues: auto or one of {', '.join(CUE_SETS)}, got {self.describer_cues!r}")
        return self.describer_cues  # type: ignore[return-value]


def parse_methods(text: str) -> tuple[str, ...]:
    """Method names in order; ``svm`` / ``lstm`` / ``capformer`` stand for both forms (``_sim``, ``_jaad``)."""
    names: list[str] = []
    for n in (n.strip() for n in text.split(",") if n.strip()):
        names.extend(m for m in ALIASES.get(n, (n,)) if m not in names)
    unknown = [n for n in names if n not in METHODS]
    if not names or unknown:
        raise InputError(f"--methods: unknown method(s) {', '.join(unknown) or '(none given)'} "
                         f"(known: {', '.join(METHODS)}; svm, lstm, capformer = both forms)")
    return tuple(names)


# ---------------------------------------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Prepared:
    """Everything computed once per window and shared by every method."""

    samples: list[Sample]
    inputs: list[ReasonerInput]
    kinematic: pd.DataFrame  # candidate numbers of the threshold rule
    tags: pd.DataFrame  # tags at the window's last frame


def prepare(samples: Sequence[Sample], history: History = "window",
            adapter: KinematicAdapter | None = None, cues: CueSet = "full") -> Prepared:
    adapter = adapter or KinematicAdapter()
    describer = AnnotationDescriber(cues)
    inputs, kin_rows, tag_rows = [], [], []
    dt = 1.0 / adapter.config.fps
    for s in samples:
        geom = adapter.geometry(s, history)
        buffer = geom.buffer(dt)
        inputs.append(ReasonerInput(
            trajectory=buffer, description=describer.describe(s, geom),
            context=EpisodeContext(scenario_id=s.scenario_id, method="", seed=0, t=float(geom.t[-1]))))
        kin_rows.append(kinematic_features(kinematic_evidence(buffer), s))
        tag_rows.append(tag_features(s))
    return Prepared(samples=list(samples), inputs=inputs, kinematic=pd.DataFrame(kin_rows),
                    tags=pd.DataFrame(tag_rows).fillna(""))


# ---------------------------------------------------------------------------------------------------------
# methods
# ---------------------------------------------------------------------------------------------------------


@dataclass
class MethodOutput:
    prediction: np.ndarray  # 1 = crossing (non_yielding)
    score: np.ndarray  # nan where the method gives none
    fallback: np.ndarray  # bool
    fallback_reason: list[str]
    seconds: float
    notes: list[str] = field(default_factory=list)


def reasoner_options(settings: RunSettings, name: str) -> dict[str, Any]:
    opts = dict(settings.options.get(name, {}))
    if name == "rule_based":
        opts.pop("server", None)  # [servers.reasoning] is for the model-backed methods; the rule has no server
    else:
        opts["backend"] = settings.backend
    return opts


def run_reasoner(name: str, prepared: Prepared, options: dict[str, Any],
                 progress: Callable[[str], None] = lambda _m: None) -> MethodOutput:
    """Decide every window with the registered reasoner ``name`` (built exactly as the closed loop builds it)."""
    reasoner = make(REASONERS, "reasoner", name, options, where=f"methods.{name}.options")
    n = len(prepared.inputs)
    pred = np.zeros(n, dtype=int)
    score = np.full(n, math.nan)
    fallback = np.zeros(n, dtype=bool)
    reasons = [""] * n
    t0 = time.perf_counter()
    try:
        for i, inp in enumerate(prepared.inputs):
            d = reasoner.decide(replace(inp, context=replace(inp.context, method=name)))
            pred[i] = int(d.intent == "non_yielding")
            value = d.extras.get("score")
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                score[i] = float(value)
            fallback[i] = d.fallback
            reasons[i] = d.fallback_reason
            if (i + 1) % 2000 == 0:
                progress(f"  {name}: {i + 1}/{n}")
    finally:
        reasoner.close()
    return MethodOutput(pred, score, fallback, reasons, time.perf_counter() - t0)


def run_references(names: Sequence[str], prepared: Prepared, subset: Subset, settings: RunSettings
                   ) -> dict[str, MethodOutput]:
    n = len(prepared.samples)
    t0 = time.perf_counter()
    results = run_ceilings(names, prepared.samples, prepared.kinematic, prepared.tags, subset, settings.cv_folds,
                           settings.seed)
    seconds = (time.perf_counter() - t0) / max(1, len(names))
    return {name: MethodOutput(r.prediction, r.score, np.zeros(n, dtype=bool), [""] * n, seconds,
                               notes=r.chosen) for name, r in results.items()}


# ---------------------------------------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------------------------------------


def sample_rows(method: str, subset: Subset, samples: Sequence[Sample], out: MethodOutput) -> pd.DataFrame:
    return pd.DataFrame({
        "method": method, "subset": subset,
        "video": [s.video_id for s in samples], "pedestrian": [s.ped_id for s in samples],
        "frame": [s.end_frame for s in samples], "tte": [s.tte for s in samples],
        "age_group": [s.age_group or "unknown" for s in samples], "jaad_age": [s.jaad_age or "" for s in samples],
        "truth": [s.intent for s in samples],
        "prediction": np.where(out.prediction == 1, "non_yielding", "yielding"),
        "score": out.score, "fallback": out.fallback.astype(int), "fallback_reason": out.fallback_reason,
        "kind": [s.kind for s in samples], "event_source": [s.event_source for s in samples],
    }, columns=list(SAMPLE_COLUMNS))


def summarise(rows: pd.DataFrame) -> pd.DataFrame:
    """Per method x subset x age group (and all): scores with intervals (stats.scores)."""
    records = []
    for (method, subset), group in rows.groupby(["method", "subset"], sort=False):
        for age in AGE_ROWS:
            part = group if age == "all" else group[group["age_group"] == age]
            if part.empty:
                continue
            y = (part["truth"] == "non_yielding").to_numpy(int)
            p = (part["prediction"] == "non_yielding").to_numpy(int)
            rec = {"method": method, "subset": subset, "age_group": age,
                   "n_pedestrians": part[["video", "pedestrian"]].drop_duplicates().shape[0]}
            rec.update(scores(y, p, part["score"].to_numpy(float)))
            rec["fallbacks"] = int(part["fallback"].sum())
            records.append(rec)
    return pd.DataFrame(records)


def _fmt(value: float, lo: float | None = None, hi: float | None = None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if lo is None or math.isnan(lo):
        return f"{value:.3f}"
    return f"{value:.3f} [{lo:.2f}-{hi:.2f}]"


def format_table(summary: pd.DataFrame, age: str = "all") -> str:
    part = summary[summary["age_group"] == age]
    head = (f"{'method':<26}{'subset':<7}{'n':>6}{'peds':>6}  {'accuracy':<20}{'balanced acc.':<20}"
            f"{'F1':<7}{'precision':<20}{'recall':<20}{'AUC':<20}{'fallb.':>6}")
    lines = [head, "-" * len(head)]
    for r in part.itertuples():
        lines.append(
            f"{r.method:<26}{r.subset:<7}{r.n:>6}{r.n_pedestrians:>6}  "
            f"{_fmt(r.accuracy, r.accuracy_lo, r.accuracy_hi):<20}"
            f"{_fmt(r.balanced_accuracy, r.balanced_accuracy_lo, r.balanced_accuracy_hi):<20}"
            f"{_fmt(r.f1):<7}{_fmt(r.precision, r.precision_lo, r.precision_hi):<20}"
            f"{_fmt(r.recall, r.recall_lo, r.recall_hi):<20}{_fmt(r.auc, r.auc_lo, r.auc_hi):<20}{r.fallbacks:>6}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------------
# the run
# ---------------------------------------------------------------------------------------------------------


@dataclass
class RunResult:
    rows: pd.DataFrame
    summary: pd.DataFrame
    info: dict[str, Any]


def evaluate(samples: Sequence[Sample], settings: RunSettings,
             progress: Callable[[str], None] = lambda _m: None) -> RunResult:
    """Every method of ``settings`` on every subset; ``samples`` must cover the widest subset asked for.

    Each subset is prepared on its own (its describer cue set, ``RunSettings.cues_for``), so a JAAD_beh window
    is decided once for JAAD_beh and once, with the shared cues, inside JAAD_all.
    """
    for name in settings.methods:
        if name not in METHODS:
            raise InputError(f"unknown method {name!r} (known: {', '.join(METHODS)})")
    t0 = time.perf_counter()
    adapter = KinematicAdapter(settings.adapter)
    timings: dict[str, float] = {}
    frames = []
    notes: dict[str, Any] = {}
    counts: dict[str, Any] = {}
    references = [n for n in settings.methods if n in CEILINGS]
    sim_methods = [n for n in settings.methods if n in SIM_METHODS]
    jaad_methods = [n for n in settings.methods if n in JAAD_METHODS]
    sim_models: dict[str, Any] = {}
    sim_cache: dict[str, dict[str, tuple[int, float]]] = {}
    if sim_methods and settings.sim_models is None:
        notes["skipped"] = [f"{m}: no --sim-models folder (the models/ of 'vpi-sumo train "
                            f"experiments/paper/dataset1.toml --out X')" for m in sim_methods]
        progress(f"skipped {', '.join(sim_methods)}: no --sim-models folder given")
        sim_methods = []
    elif sim_methods:
        sim_models = load_sim_models(sorted({model_of(m) for m in sim_methods}), Path(settings.sim_models))
    for sub in settings.subsets:
        chosen = [s for s in samples if s.in_subset(sub)]
        counts[sub] = {"windows": len(chosen), "pedestrians": len({(s.video_id, s.ped_id) for s in chosen}),
                       "crossing_windows": int(sum(s.crossing for s in chosen)),
                       "describer_cues": settings.cues_for(sub)}
        if not chosen:
            continue
        t1 = time.perf_counter()
        prepared = prepare(chosen, settings.history, adapter, settings.cues_for(sub))
        timings[f"prepare_{sub}_s"] = time.perf_counter() - t1
        progress(f"JAAD_{sub}: prepared {len(chosen)} windows in {timings[f'prepare_{sub}_s']:.1f} s "
                 f"(describer cues: {settings.cues_for(sub)})")
        for name in settings.methods:
            if name not in REASONER_METHODS:
                continue
            out = run_reasoner(name, prepared, reasoner_options(settings, name), progress)
            timings[f"{name}_{sub}_s"] = out.seconds
            progress(f"  {name}: {len(chosen)} windows in {out.seconds:.1f} s")
            frames.append(sample_rows(name, sub, chosen, out))
        if references:
            t1 = time.perf_counter()
            for name, out in run_references(references, prepared, sub, settings).items():
                frames.append(sample_rows(name, sub, chosen, out))
                notes[f"{name}/{sub}"] = out.notes
            timings[f"references_{sub}_s"] = time.perf_counter() - t1
            progress(f"  reference predictors: {timings[f'references_{sub}_s']:.1f} s")
        if sim_methods or jaad_methods:
            frames.extend(_run_baselines(sim_methods, jaad_methods, sim_models, sim_cache, prepared, sub,
                                         settings, adapter, timings, notes, progress))
    rows = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=list(SAMPLE_COLUMNS))
    summary = summarise(rows)
    timings["total_s"] = time.perf_counter() - t0
    info = {"settings": _settings_json(settings), "timings_s": {k: round(v, 2) for k, v in timings.items()},
            "rules_chosen_per_fold": notes, "counts": counts}
    return RunResult(rows=rows, summary=summary, info=info)


def _run_baselines(sim_methods: Sequence[str], jaad_methods: Sequence[str], sim_models: dict[str, Any],
                   sim_cache: dict[str, dict[str, tuple[int, float]]], prepared: Prepared, sub: Subset,
                   settings: RunSettings, adapter: KinematicAdapter, timings: dict[str, float],
                   notes: dict[str, Any], progress: Callable[[str], None]) -> list[pd.DataFrame]:
    """Both forms of the supervised baselines on one subset's windows (the buffers the reasoners got)."""
    chosen = prepared.samples
    n = len(chosen)
    windows = labelled_windows(chosen, adapter, settings.history,
                               buffers=[inp.trajectory for inp in prepared.inputs])
    buffers = [w.buffer for w in windows]
    y = np.array([int(w.intent == "non_yielding") for w in windows], dtype=int)
    splits = folds(y, [w.video_id for w in windows], settings.cv_folds, settings.seed) if jaad_methods else []
    outputs = run_baselines(sim_methods, sim_models, jaad_methods, buffers, [w.scenario_id for w in windows], y,
                            [(w.video_id, w.ped_id) for w in windows], splits, sim_cache,
                            overrides=settings.model_overrides, max_train=settings.baseline_max_train,
                            seed=settings.seed, workers=settings.workers, progress=progress)
    frames = []
    for name in [*sim_methods, *jaad_methods]:
        res = outputs[name]
        timings[f"{name}_{sub}_s"] = res.seconds
        notes[f"{name}/{sub}"] = res.notes
        if res.fit_info:
            notes[f"{name}/{sub}/fit"] = res.fit_info
        progress(f"  {name}: {n} windows in {res.seconds:.1f} s")
        out = MethodOutput(res.prediction, res.score, np.zeros(n, dtype=bool), [""] * n, res.seconds)
        frames.append(sample_rows(name, sub, chosen, out))
    return frames


def _settings_json(settings: RunSettings) -> dict[str, Any]:
    out = asdict(settings)
    for opts in out.get("options", {}).values():  # never write a key, only where it is read from
        server = opts.get("server") if isinstance(opts, dict) else None
        if isinstance(server, dict):
            server.pop("api_key", None)
    return out


def write_outputs(result: RunResult, out_dir: Path, extra: dict[str, Any] | None = None) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "samples.csv", out_dir / "summary.csv", out_dir / "run.json"]
    result.rows.to_csv(paths[0], index=False, float_format="%.6g")
    result.summary.to_csv(paths[1], index=False, float_format="%.6g")
    paths[2].write_text(json.dumps({**result.info, **(extra or {})}, indent=2, default=str), encoding="utf-8")
    return paths
