"""``vpi-sumo reproduce``: the paper's experiments on the offline backend, in one command.

Stages (each one isolated: a failure is recorded and the next stage runs):

1. ``dataset1``: collect the Dataset 1 trajectory buffers, train SVM / BiLSTM / CAPformer on the 70/30
   stratified split (paper Sec. 4.2: 78 train / 34 test) into ``DIR/models`` (cross-validation on request),
   run the non-learned methods on all Dataset 1 scenarios (``DIR/dataset1``) and the supervised ones on the
   held-out test scenarios (``DIR/dataset1_supervised``);
2. ``dataset2``: rule-based, uniform, adaptive and the α-sensitivity variants (``DIR/dataset2``);
3. ``dataset3``: the five configurations of Tables 9-10 (``DIR/dataset3``) and the no-pedestrian traversal
   baseline (``DIR/dataset3_no_pedestrian``).

Every results folder gets its tables and figures (``vpi-sumo report``); ``DIR/paper_comparison.md`` and
``.csv`` set our figures beside the paper's (Tables 3, 5-6, 9-10) from the episodes of every folder present,
and ``DIR/reproduce.json`` records the stages, their wall times and the command. The configs are the files
of ``experiments/paper/``; ``--quick`` scales every dataset down for a fast look.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vpi_sumo.errors import InputError
from vpi_sumo.evaluation import paper

if TYPE_CHECKING:  # the CLI builds its parser on every call: pandas and the loader load when used
    import pandas as pd

    from vpi_sumo.experiments.config import ExperimentConfig

#: The configs shipped with the repository (the package is installed from the checkout).
PAPER_CONFIGS = Path(__file__).resolve().parents[2] / "experiments" / "paper"
DATASETS: tuple[str, ...] = ("dataset1", "dataset2", "dataset3")
SUPERVISED: tuple[str, ...] = ("svm", "lstm", "capformer")
#: Dataset 3's traversal baseline config (``[simulation] pedestrian = false``).
NO_PEDESTRIAN = "dataset3_no_pedestrian"

#: ``--quick``: scenarios per dataset (strata keep their proportions), the α variants kept, and tiny neural
#: baselines without cross-validation, so the whole run takes about a minute on two cores.
QUICK_COUNTS: dict[str, int] = {"dataset1": 20, "dataset2": 18, "dataset3": 16}
QUICK_ALPHAS: tuple[str, ...] = ("1.0", "1.6")
QUICK_MODEL_OVERRIDES: dict[str, dict[str, Any]] = {
    "lstm": {"hidden": 16, "layers": 1, "epochs": 4, "patience": 2},
    "capformer": {"d_model": 32, "heads": 2, "layers": 1, "ff": 64, "head_hidden": 16, "epochs": 4,
                  "patience": 2},
}

#: Paper method order of Table 3 and Dataset 3, and the Dataset 2 controller variants -> our method names.
TABLE3_METHODS: tuple[str, ...] = ("rule_based", "svm", "lstm", "capformer", "vision_only", "kinematics_only",
                                   "zero_shot", "few_shot")
DATASET3_METHODS: tuple[str, ...] = ("rule_based", "vision_only", "kinematics_only", "zero_shot", "few_shot")
DATASET2_VARIANTS: dict[str, str] = {"rule": "rule_based", "uniform": "few_shot_uniform", "adaptive": "few_shot"}
ALPHA_METHOD = "few_shot_alpha{alpha}"

OFFLINE_NOTE = (
    "Offline backend: frames come from the project's synthetic OpenCV camera over SUMO (not CARLA), the "
    "vision descriptions from the built-in pixels-only describer (not Qwen3-VL 8B) and the decisions from the "
    "built-in evidence reasoner (not GPT-OSS 20B). These are not the paper's models; the figures show what "
    "this pipeline does, not what the paper's models would do here."
)


# ------------------------------------------------------------------------------------------------ configs


def read_paper_config(name: str, configs_dir: Path | None = None, *, count: int | None = None,
                      alphas: Sequence[str] | None = None, methods: Sequence[str] | None = None,
                      model_dir: Path | None = None) -> ExperimentConfig:
    """Load ``experiments/paper/<name>.toml``, optionally scaled to ``count`` scenarios (the generator keeps
    the strata proportions), restricted to ``methods`` and to the α variants ``alphas``, with the supervised
    methods' ``model_dir`` pointed at ``model_dir``."""
    from vpi_sumo.experiments.config import config_from_dict, read_toml  # noqa: PLC0415

    configs_dir = configs_dir or PAPER_CONFIGS
    path = configs_dir / f"{name}.toml"
    raw = read_toml(path, "paper config", f"--configs names the folder holding {name}.toml")
    if count is not None:
        gen = raw.get("scenarios", {}).get("generate")
        if not isinstance(gen, dict):
            raise InputError(f"{path}: scenarios.generate: a single generator table is needed to scale it")
        gen["count"] = count
    section = raw.get("methods", {})
    run = list(section.get("run", []))
    if methods is not None:
        run = [m for m in run if m in methods]
    if alphas is not None:
        keep = {ALPHA_METHOD.format(alpha=a) for a in alphas}
        run = [m for m in run if not m.startswith(ALPHA_METHOD.format(alpha="")) or m in keep]
    if not run:
        raise InputError(f"{path}: methods.run: no method left to run")
    raw["methods"] = {"run": run, **{k: v for k, v in section.items() if k in run}}
    if model_dir is not None:
        for m in run:
            if m in SUPERVISED or raw["methods"].get(m, {}).get("reasoner") in SUPERVISED:
                table = raw["methods"].setdefault(m, {})
                table.setdefault("options", {})["model_dir"] = str(model_dir)
    return config_from_dict(raw, base_dir=path.parent, path=path)


@dataclass
class Plan:
    """What one reproduction runs: the datasets, the scale and where things go."""

    out: Path
    datasets: tuple[str, ...] = DATASETS
    counts: dict[str, int] = field(default_factory=dict)  # dataset -> scenarios (empty: the configs' own)
    alphas: tuple[str, ...] | None = None  # None: every α variant of dataset2.toml
    model_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    # the comparison scores the held-out split (the paper's protocol); the cross-validation of `vpi-sumo
    # train` trains every model five more times for a figure the paper does not report, so it is opt-in
    cv_folds: int = 0
    reuse_models: bool = False  # True: use DIR/models from an earlier run instead of training
    baselines: tuple[str, ...] | None = None  # None: dataset1.toml's [train] models
    quick: bool = False
    configs_dir: Path = PAPER_CONFIGS

    @classmethod
    def make(cls, out: Path, *, quick: bool = False, datasets: Sequence[str] | None = None,
             counts: dict[str, int] | None = None, configs_dir: Path | None = None,
             baselines: Sequence[str] | None = None, cv_folds: int = 0, reuse_models: bool = False) -> Plan:
        chosen = tuple(datasets) if datasets else DATASETS
        for d in chosen:
            if d not in DATASETS:
                raise InputError(f"--datasets: unknown dataset '{d}' (known: {', '.join(DATASETS)})")
        for b in baselines or ():
            if b not in SUPERVISED:
                raise InputError(f"--baselines: unknown baseline '{b}' (known: {', '.join(SUPERVISED)})")
        if cv_folds < 0 or cv_folds == 1:
            raise InputError(f"--cv-folds: use 0 (skip) or at least 2, got {cv_folds}")
        plan = cls(out=out, datasets=chosen, quick=quick, configs_dir=configs_dir or PAPER_CONFIGS,
                   baselines=tuple(baselines) if baselines else None, cv_folds=cv_folds,
                   reuse_models=reuse_models)
        if quick:
            plan.counts = dict(QUICK_COUNTS)
            plan.alphas = QUICK_ALPHAS
            plan.model_overrides = {k: dict(v) for k, v in QUICK_MODEL_OVERRIDES.items()}
        plan.counts.update(counts or {})
        for name, n in plan.counts.items():
            if n < 1:
                raise InputError(f"counts.{name}: must be >= 1, got {n}")
        return plan

    def folders(self) -> list[Path]:
        names = {"dataset1": ["dataset1", "dataset1_supervised"], "dataset2": ["dataset2"],
                 "dataset3": ["dataset3", NO_PEDESTRIAN]}
        return [self.out / f for d in self.datasets for f in names[d]]


# ------------------------------------------------------------------------------------------------ stages


@dataclass
class StageResult:
    name: str
    status: str = "ok"  # ok | failed | skipped
    wall_s: float = 0.0
    episodes: int = 0
    errors: int = 0
    folder: str = ""
    detail: str = ""


def train_baselines(plan: Plan, workers: int, log: Callable[[str], None]) -> dict[str, Any]:
    """Train the supervised baselines on Dataset 1's train split into ``DIR/models``; returns metrics.json."""
    from vpi_sumo.baselines.train import check_ready, train_and_save  # noqa: PLC0415
    from vpi_sumo.experiments.buffers import collect_buffers  # noqa: PLC0415

    config = read_paper_config("dataset1", plan.configs_dir, count=plan.counts.get("dataset1"),
                               methods=["rule_based"])
    train = config.raw.get("train", {})
    names = [m for m in train.get("models", SUPERVISED) if m in (plan.baselines or SUPERVISED)]
    if not names:
        raise InputError("train.models: none of the selected baselines is listed")
    seed = int(train.get("seed", config.seed))
    folds = plan.cv_folds
    overrides = {k: v for k, v in plan.model_overrides.items() if k in names}
    check_ready(names, overrides)
    samples = collect_buffers(config, workers)
    missing = sum(1 for s in samples if s.buffer is None)
    log(f"Dataset 1: {len(samples)} buffers collected ({missing} scenarios without a trigger)")
    metrics, table = train_and_save(samples, plan.out, names, overrides, seed, folds, log=log)
    log(table)
    return metrics


def saved_models(out: Path) -> dict[str, Any]:
    """``DIR/models/metrics.json`` of an earlier training (its split and the models it saved)."""
    path = out / "models" / "metrics.json"
    try:
        metrics = json.loads(path.read_text())
        if not isinstance(metrics["split"]["test"], list) or not isinstance(metrics["models"], dict):
            raise TypeError("no split or models")
    except FileNotFoundError:
        raise InputError(f"{path}: not found (--reuse-models needs an earlier training in this --out)") from None
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(f"{path}: not a metrics file of 'vpi-sumo train' (no split or models)") from None
    return metrics


def _sweep(config: ExperimentConfig, folder: Path, workers: int, overwrite: bool, progress: bool,
           stage: StageResult, log: Callable[[str], None]) -> None:
    from vpi_sumo.evaluation.figures import build_figures  # noqa: PLC0415
    from vpi_sumo.evaluation.tables import build_tables  # noqa: PLC0415
    from vpi_sumo.experiments.sweep import run_sweep  # noqa: PLC0415

    summary = run_sweep(config, folder, workers=workers, overwrite=overwrite, progress=progress,
                        argv=sys.argv)
    stage.episodes, stage.errors = summary.episodes, summary.errors
    stage.folder = str(folder)
    log(f"{stage.name}: {summary.episodes} episodes ({summary.errors} failed) in {summary.wall_s:.1f} s")
    build_tables(folder)
    build_figures(folder, scope=config.metrics["ttc_scope"])


def _stage(name: str, results: list[StageResult], log: Callable[[str], None], body: Callable[[StageResult], None],
           ) -> StageResult:
    """Run one stage; any exception fails this stage only (with its message kept), never the reproduction."""
    stage = StageResult(name)
    start = time.perf_counter()
    try:
        body(stage)
    except Exception as exc:  # one dataset's failure must not lose the others
        stage.status = "failed"
        stage.detail = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:400]
        log(f"{name}: FAILED ({stage.detail})")
        if os.environ.get("VPI_SUMO_DEBUG"):
            traceback.print_exc()
    stage.wall_s = time.perf_counter() - start
    results.append(stage)
    return stage


def _skip(name: str, results: list[StageResult], reason: str, log: Callable[[str], None]) -> None:
    results.append(StageResult(name, status="skipped", detail=reason))
    log(f"{name}: skipped ({reason})")


@dataclass
class Reproduction:
    out: Path
    stages: list[StageResult]
    wall_s: float
    comparison_md: Path | None
    comparison_csv: Path | None


def check_out(plan: Plan, overwrite: bool) -> None:
    """Refuse, before anything runs, to overwrite results already in DIR (unless ``overwrite``)."""
    out = plan.out
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    if overwrite:
        return
    taken = [f for f in plan.folders() if (f / "episodes.csv").exists()]
    if "dataset1" in plan.datasets and not plan.reuse_models and (out / "models" / "metrics.json").exists():
        taken.insert(0, out / "models")
    if taken:
        raise InputError(f"--out {out}: already holds results ({taken[0]}); choose another --out or "
                         "--overwrite")


def run_reproduction(plan: Plan, *, workers: int = 1, overwrite: bool = False, progress: bool = True,
                     log: Callable[[str], None] = print) -> Reproduction:
    """Run every stage of ``plan`` and write the comparison; see the module docstring."""
    if workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers}")
    check_out(plan, overwrite)
    # every config is read (and so validated) before anything runs
    configs: dict[str, ExperimentConfig] = {}
    for name in plan.datasets:
        configs[name] = read_paper_config(name, plan.configs_dir, count=plan.counts.get(name),
                                          alphas=plan.alphas if name == "dataset2" else None,
                                          model_dir=plan.out / "models")
    if "dataset3" in plan.datasets:
        configs[NO_PEDESTRIAN] = read_paper_config(NO_PEDESTRIAN, plan.configs_dir,
                                                   count=plan.counts.get("dataset3"))
    plan.out.mkdir(parents=True, exist_ok=True)
    started = dt.datetime.now(dt.UTC)
    t0 = time.perf_counter()
    results: list[StageResult] = []
    sweep = {"workers": workers, "overwrite": overwrite, "progress": progress, "log": log}

    if "dataset1" in plan.datasets:
        d1 = configs["dataset1"]
        split: dict[str, Any] = {}

        def train(stage: StageResult) -> None:
            metrics = saved_models(plan.out) if plan.reuse_models else train_baselines(plan, workers, log)
            models = sorted(m for m in metrics["models"] if m in (plan.baselines or SUPERVISED))
            split.update(metrics["split"], models=models)
            if plan.reuse_models:
                log(f"train: reusing {', '.join(models)} from {plan.out / 'models'}")
            stage.folder = str(plan.out / "models")
            stage.episodes = len(split["train"]) + len(split["test"])
            stage.detail = f"{len(split['train'])} train / {len(split['test'])} test scenarios" + (
                ", models reused" if plan.reuse_models else "")

        def run_d1(stage: StageResult) -> None:
            cfg = _subset(d1, methods=[m.name for m in d1.methods if m.reasoner not in SUPERVISED])
            _sweep(cfg, plan.out / "dataset1", stage=stage, **sweep)

        def run_d1_supervised(stage: StageResult) -> None:
            test = set(split["test"])
            trained_models = set(split.get("models", ()))
            cfg = _subset(d1, methods=[m.name for m in d1.methods if m.reasoner in trained_models],
                          scenario_ids=test)
            _sweep(cfg, plan.out / "dataset1_supervised", stage=stage, **sweep)
            stage.detail = "supervised methods on the held-out test scenarios"

        trained = _stage("train", results, log, train)
        _stage("dataset1", results, log, run_d1)
        if trained.status == "ok":
            _stage("dataset1_supervised", results, log, run_d1_supervised)
        else:
            _skip("dataset1_supervised", results, "the baselines did not train", log)
    if "dataset2" in plan.datasets:
        _stage("dataset2", results, log,
               lambda stage: _sweep(configs["dataset2"], plan.out / "dataset2", stage=stage, **sweep))
    if "dataset3" in plan.datasets:
        _stage("dataset3", results, log,
               lambda stage: _sweep(configs["dataset3"], plan.out / "dataset3", stage=stage, **sweep))
        _stage(NO_PEDESTRIAN, results, log,
               lambda stage: _sweep(configs[NO_PEDESTRIAN], plan.out / NO_PEDESTRIAN, stage=stage, **sweep))

    md = csv = None
    comparison = StageResult("comparison")
    start = time.perf_counter()
    try:
        rows = comparison_rows(plan.out)
        wall = time.perf_counter() - t0
        md, csv = write_comparison(plan.out, rows, _run_info(plan, workers, started, wall, results))
        comparison.folder, comparison.episodes = str(md), len(rows)
    except Exception as exc:  # the sweeps' results stay on disk whatever happens here
        comparison.status, comparison.detail = "failed", f"{type(exc).__name__}: {exc}"[:400]
        log(f"comparison: FAILED ({comparison.detail})")
    comparison.wall_s = time.perf_counter() - start
    results.append(comparison)
    wall = time.perf_counter() - t0
    info = _run_info(plan, workers, started, wall, results)
    (plan.out / "reproduce.json").write_text(json.dumps(info, indent=2))
    return Reproduction(plan.out, results, wall, md, csv)


def _subset(config: ExperimentConfig, *, methods: Sequence[str], scenario_ids: set[str] | None = None
            ) -> ExperimentConfig:
    import copy  # noqa: PLC0415

    cfg = copy.copy(config)
    cfg.methods = [m for m in config.methods if m.name in methods]
    if not cfg.methods:
        raise InputError(f"{config.name}: no method to run in this stage")
    if scenario_ids is not None:
        cfg.scenarios = [s for s in config.scenarios if s.id in scenario_ids]
        if not cfg.scenarios:
            raise InputError(f"{config.name}: none of the split's test scenarios is in the config")
    return cfg


def _run_info(plan: Plan, workers: int, started: dt.datetime, wall: float, stages: list[StageResult]
              ) -> dict[str, Any]:
    return {
        "command": " ".join(["vpi-sumo", *sys.argv[1:]]) if sys.argv and sys.argv[0].endswith("vpi-sumo")
        else " ".join(sys.argv),
        "started": started.isoformat(timespec="seconds"),
        "wall_s": round(wall, 1),
        "workers": workers,
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "quick": plan.quick,
        "datasets": list(plan.datasets),
        "counts": plan.counts,
        "stages": [asdict(s) for s in stages],
    }


# ------------------------------------------------------------------------------------------------ comparison

COMPARISON_COLUMNS: tuple[str, ...] = ("section", "metric", "stratum", "method", "paper", "ours", "paper_n",
                                       "ours_n", "note")


def _load(folder: Path) -> pd.DataFrame | None:
    from vpi_sumo.evaluation.tables import load_episodes  # noqa: PLC0415

    if not (folder / "episodes.csv").is_file():
        return None
    valid, _ = load_episodes(folder)
    return valid


def _test_ids(out: Path) -> list[str]:
    path = out / "models" / "metrics.json"
    if not path.is_file():
        return []
    return list(json.loads(path.read_text()).get("split", {}).get("test", []))


def _row(section: str, metric: str, stratum: str, method: str, paper_value: float | None, ours: float,
         paper_n: int | None, ours_n: int, note: str = "") -> dict[str, Any]:
    return {"section": section, "metric": metric, "stratum": stratum, "method": method,
            "paper": paper_value, "ours": ours, "paper_n": paper_n, "ours_n": ours_n, "note": note}


def comparison_rows(out: Path) -> pd.DataFrame:
    """Our figures beside the paper's, from the episodes of every results folder under ``out``.

    ``ours_n`` is the number of episodes behind each figure (for rates: the episodes with a prediction, for
    FNR the non-yielding ones, for false alarms the yielding ones); ``paper_n`` the paper's denominator.
    """
    import pandas as pd  # noqa: PLC0415

    from vpi_sumo.evaluation.tables import summarize  # noqa: PLC0415

    rows: list[dict[str, Any]] = []
    d1, d1s = _load(out / "dataset1"), _load(out / "dataset1_supervised")
    test = set(_test_ids(out))
    sec = "Table 3 (Dataset 1): intent"
    for method in TABLE3_METHODS:
        src = d1s if method in SUPERVISED else d1
        if src is None or method not in set(src["method"]):
            continue
        eps = src[src["method"] == method]
        parts = [("test split", eps[eps["scenario_id"].isin(test)])] if method in SUPERVISED else [
            ("all", eps), ("test split", eps[eps["scenario_id"].isin(test)])]
        for stratum, part in parts:
            if not len(part) or (stratum == "test split" and not test):
                continue
            s = summarize(part)
            ny = int(((part["intent"] == "non_yielding") & part["pred_intent"].notna()).sum())
            for metric, value in zip(("accuracy_pct", "recall_ny_pct", "fnr_pct"), paper.TABLE3_INTENT[method],
                                     strict=True):
                rows.append(_row(sec, metric, stratum, method, value, s[metric], None,
                                 s["n_predicted"] if metric == "accuracy_pct" else ny))
    d2 = _load(out / "dataset2")
    if d2 is not None:
        sec = "Tables 5-6 (Dataset 2): by age group"
        for variant, method in DATASET2_VARIANTS.items():
            for age in ("child", "adult", "senior"):
                part = d2[(d2["method"] == method) & (d2["age_group"] == age)]
                if not len(part):
                    continue
                s = summarize(part)
                conflicts, fnr, ttc = paper.DATASET2_BY_AGE[age][variant]
                ny = int(((part["intent"] == "non_yielding") & part["pred_intent"].notna()).sum())
                rows.append(_row(sec, "conflicts", age, method, conflicts, s["conflicts"],
                                 paper.DATASET2_N_PER_AGE, s["n"]))
                rows.append(_row(sec, "fnr_pct", age, method, fnr, s["fnr_pct"], paper.DATASET2_NY_PER_AGE, ny))
                rows.append(_row(sec, "mean_min_ttc_s", age, method, ttc, s["mean_min_ttc_s"], None,
                                 s["n_min_ttc"]))
        sec = "Dataset 2: alpha sensitivity"
        for age, table in paper.ALPHA_SENSITIVITY_CONFLICTS.items():
            for alpha, conflicts in table.items():
                method = ALPHA_METHOD.format(alpha=f"{alpha:.1f}")
                part = d2[(d2["method"] == method) & (d2["age_group"] == age)]
                if not len(part):
                    continue
                s = summarize(part)
                rows.append(_row(sec, "conflicts", f"{age} alpha={alpha:.1f}", method, conflicts,
                                 s["conflicts"], paper.DATASET2_N_PER_AGE, s["n"]))
    d3 = _load(out / "dataset3")
    if d3 is not None:
        sec = "Tables 9-10 (Dataset 3): safety and efficiency"
        for method in DATASET3_METHODS:
            part = d3[d3["method"] == method]
            if not len(part):
                continue
            s = summarize(part)
            n_y = int((part["intent"] == "yielding").sum())
            rows.append(_row(sec, "conflicts", "all", method, paper.DATASET3_CONFLICTS.get(method),
                             s["conflicts"], paper.DATASET3_N, s["n"]))
            rows.append(_row(sec, "median_min_ttc_s", "all", method, paper.DATASET3_MEDIAN_MIN_TTC_S.get(method),
                             s["median_min_ttc_s"], None, s["n_min_ttc"]))
            rows.append(_row(sec, "mean_min_ttc_s", "all", method, paper.DATASET3_MEAN_MIN_TTC_S.get(method),
                             s["mean_min_ttc_s"], None, s["n_min_ttc"]))
            rows.append(_row(sec, "false_alarms", "yielding", method, paper.DATASET3_FALSE_ALARMS.get(method),
                             s["false_alarms"], paper.DATASET3_YIELDING, n_y))
            traversal = paper.DATASET3_TRAVERSAL_S.get(method, (None, None, None))
            for metric, stratum, value, column in (
                    ("traversal_s", "yielding", traversal[0], "traversal_yielding_s"),
                    ("traversal_s", "non_yielding", traversal[1], "traversal_non_yielding_s"),
                    ("traversal_s", "combined", traversal[2], "traversal_s")):
                sub = part if stratum == "combined" else part[part["intent"] == stratum]
                rows.append(_row(sec, metric, stratum, method, value, s[column], None,
                                 int(sub["traversal_time_s"].notna().sum())))
    d3n = _load(out / NO_PEDESTRIAN)
    if d3n is not None and len(d3n):
        rows.append(_row("Tables 9-10 (Dataset 3): safety and efficiency", "traversal_s", "no pedestrian",
                         "no_pedestrian", paper.NO_PEDESTRIAN_TRAVERSAL_S, summarize(d3n)["traversal_s"], None,
                         int(d3n["traversal_time_s"].notna().sum()),
                         "same scenarios, target pedestrian kept away; timed from the zone entry"))
    for folder in ("dataset1", "dataset1_supervised", "dataset2", "dataset3", NO_PEDESTRIAN):
        df = _load(out / folder)
        if df is None:
            continue
        for method, part in df.groupby("method", sort=False):
            rows.append(_row("Collisions", "collisions", folder, str(method), None,
                             int((part["collision"] == 1).sum()), None, len(part), "not reported by the paper"))
    return pd.DataFrame(rows, columns=list(COMPARISON_COLUMNS))


# ------------------------------------------------------------------------------------------------ writing


def _fmt(value: Any, metric: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if metric.endswith("_pct"):
        return f"{float(value):.1f}"
    if metric.endswith("_s"):
        return f"{float(value):.2f}"
    return f"{int(value)}"


def _count(value: Any, n: Any, metric: str) -> str:
    text = _fmt(value, metric)
    missing = n is None or (isinstance(n, float) and math.isnan(n))
    return text if text == "–" or missing else f"{text} / {int(n)}"


def _md_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return lines + [""]


def _triple(frame: pd.DataFrame, column: str) -> str:
    """"accuracy / recall / FNR" of one method and stratum of the Table 3 rows."""
    if not len(frame):
        return "–"
    vals = [frame.loc[frame["metric"] == m, column] for m in ("accuracy_pct", "recall_ny_pct", "fnr_pct")]
    return " / ".join(_fmt(v.iloc[0] if len(v) else None, "x_pct") for v in vals)


def _cell(rows: pd.DataFrame, metric: str, stratum: str, count: bool = False) -> str:
    """"paper → ours" for one metric and stratum of one method's rows."""
    r = rows[(rows["metric"] == metric) & (rows["stratum"] == stratum)]
    if not len(r):
        return "–"
    r = r.iloc[0]
    ours = _count(r["ours"], r["ours_n"], metric) if count else _fmt(r["ours"], metric)
    return f"{_fmt(r['paper'], metric)} → {ours}"


def comparison_markdown(rows: pd.DataFrame, info: dict[str, Any]) -> str:
    lines = ["# Paper comparison: VLM-VPI on SUMO, offline backend", "",
             f"> {OFFLINE_NOTE}", "",
             f"- run started {info['started']}, command `{info['command']}`",
             f"- {info['workers']} worker process(es) on {info['cpu_count']} CPU core(s), wall time "
             f"{info['wall_s']:.0f} s{' (--quick: scaled-down datasets)' if info['quick'] else ''}",
             "- counts are shown as ours / our episodes; the paper's denominators are 200 (Dataset 3), 60 per age "
             "group (Dataset 2) and 108 yielding (false alarms); '–' = not reported or not run", ""]
    status = [[s["name"], s["status"], str(s["episodes"]), str(s["errors"]), f"{s['wall_s']:.0f}",
               s["detail"] or ""] for s in info["stages"]]
    lines += ["## Stages", ""] + _md_table(["stage", "status", "episodes", "failed", "wall s", "detail"], status)

    t3 = rows[rows["section"].str.startswith("Table 3")]
    if len(t3):
        lines += ["## Table 3 (Dataset 1): intent classification", "",
                  "Accuracy / recall on non-yielding / false-negative rate, in %. The supervised baselines are "
                  "scored on the held-out test split only; the other methods on all Dataset 1 scenarios and on "
                  "the same test split (like for like).", ""]
        body = []
        for method in TABLE3_METHODS:
            sub = t3[t3["method"] == method]
            if not len(sub):
                continue

            allp, testp = sub[sub["stratum"] == "all"], sub[sub["stratum"] == "test split"]
            n_all = allp["ours_n"].iloc[0] if len(allp) else None
            n_test = testp["ours_n"].iloc[0] if len(testp) else None
            body.append([method, _triple(sub.head(3), "paper"),
                         _triple(allp, "ours") + (f" (n={int(n_all)})" if n_all is not None else ""),
                         _triple(testp, "ours") + (f" (n={int(n_test)})" if n_test is not None else "")])
        lines += _md_table(["method", "paper", "ours, all", "ours, test split"], body)

    t2 = rows[rows["section"].str.startswith("Tables 5-6")]
    if len(t2):
        lines += ["## Tables 5-6 (Dataset 2): demographic-adaptive vs uniform vs rule-based", "",
                  "Conflicts (min TTC < 2 s) / FNR % / mean min TTC s, paper → ours.", ""]
        body = []
        for age in ("child", "adult", "senior"):
            for method in DATASET2_VARIANTS.values():
                sub = t2[(t2["stratum"] == age) & (t2["method"] == method)]
                if not len(sub):
                    continue
                cells = [age, method]
                for metric in ("conflicts", "fnr_pct", "mean_min_ttc_s"):
                    r = sub[sub["metric"] == metric].iloc[0]
                    ours = _count(r["ours"], r["ours_n"], metric) if metric == "conflicts" else _fmt(r["ours"],
                                                                                                  metric)
                    cells.append(f"{_fmt(r['paper'], metric)} → {ours}")
                body.append(cells)
        lines += _md_table(["age group", "method", "conflicts", "FNR %", "mean min TTC s"], body)

    ta = rows[rows["section"].str.contains("alpha")]
    if len(ta):
        lines += ["## Dataset 2: α sensitivity (conflicts)", "",
                  "`few_shot_alpha<A>` runs the few-shot reasoner with α = A for children and seniors (adults "
                  "keep 1.0); conflicts are counted over that age group's scenarios.", ""]
        body = [[r["stratum"].split()[0], r["stratum"].split("=")[1], r["method"], _fmt(r["paper"], "conflicts"),
                 _count(r["ours"], r["ours_n"], "conflicts")] for _, r in ta.iterrows()]
        lines += _md_table(["age group", "α", "method", "paper (of 60)", "ours"], body)

    t9 = rows[rows["section"].str.startswith("Tables 9-10")]
    if len(t9):
        lines += ["## Tables 9-10 (Dataset 3): safety and efficiency", "",
                  "Each cell: paper → ours. Min TTC statistics are over the episodes where TTC is defined "
                  "(Eq. 11: the pedestrian in the ego's corridor and the gap closing).", ""]
        body = []
        for method in (*DATASET3_METHODS, "no_pedestrian"):
            sub = t9[t9["method"] == method]
            if not len(sub):
                continue

            body.append([method, _cell(sub, "conflicts", "all", True), _cell(sub, "median_min_ttc_s", "all"),
                         _cell(sub, "mean_min_ttc_s", "all"), _cell(sub, "false_alarms", "yielding", True),
                         _cell(sub, "traversal_s", "yielding"), _cell(sub, "traversal_s", "non_yielding"),
                         _cell(sub, "traversal_s", "combined" if method != "no_pedestrian" else "no pedestrian")])
        lines += _md_table(["method", "conflicts", "median min TTC s", "mean min TTC s", "false alarms",
                            "traversal Y s", "traversal NY s", "traversal s"], body)

    tc = rows[rows["section"] == "Collisions"]
    if len(tc):
        lines += ["## Collisions", "", "The paper reports no collision counts; a collision is the worst outcome, "
                  "so they are counted here (the ego's footprint overlapping the pedestrian, or SUMO's own "
                  "collision report).", ""]
        body = [[r["stratum"], r["method"], _count(r["ours"], r["ours_n"], "collisions")]
                for _, r in tc.iterrows()]
        lines += _md_table(["results folder", "method", "collisions / episodes"], body)
    lines += ["Every figure above is recomputed from the `episodes.csv` of the results folders next to this file "
              "(definitions: docs/metrics.md); `paper_comparison.csv` holds the same rows in long form.", ""]
    return "\n".join(lines)


def write_comparison(out: Path, rows: pd.DataFrame, info: dict[str, Any]) -> tuple[Path, Path]:
    csv_path, md_path = out / "paper_comparison.csv", out / "paper_comparison.md"
    tmp = csv_path.with_suffix(".csv.tmp")
    rows.round(4).to_csv(tmp, index=False)
    tmp.replace(csv_path)
    tmp = md_path.with_suffix(".md.tmp")
    tmp.write_text(comparison_markdown(rows, info))
    tmp.replace(md_path)
    return md_path, csv_path


def summary_table(rep: Reproduction) -> str:
    lines = [f"{'stage':<24}{'status':<9}{'episodes':>9}{'failed':>8}{'wall s':>9}  detail"]
    for s in rep.stages:
        lines.append(f"{s.name:<24}{s.status:<9}{s.episodes:>9}{s.errors:>8}{s.wall_s:>9.1f}  {s.detail}")
    lines.append(f"{'total':<24}{'':<9}{'':>9}{'':>8}{rep.wall_s:>9.1f}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------ CLI


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "reproduce", help="run the paper's three datasets on the offline backend and compare with the paper",
        description="Train the supervised baselines on Dataset 1's train split, run Datasets 1-3 (and the "
                    "no-pedestrian baseline) from experiments/paper/, write each one's tables and figures and "
                    "DIR/paper_comparison.md + .csv. Everything runs offline (built-in describer and reasoner).")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="results folder")
    p.add_argument("--workers", type=int, default=1, help="simulation processes (default 1)")
    p.add_argument("--quick", action="store_true",
                   help=f"scaled-down datasets ({'/'.join(map(str, QUICK_COUNTS.values()))} scenarios), "
                        "two α variants, tiny neural baselines")
    p.add_argument("--datasets", help="comma-separated subset of dataset1,dataset2,dataset3 (default: all)")
    p.add_argument("--baselines", help=f"comma-separated subset of {','.join(SUPERVISED)} to train and run "
                   "(default: dataset1.toml's [train] models)")
    p.add_argument("--cv-folds", type=int, default=0,
                   help="also cross-validate the baselines with this many folds (default 0: the held-out "
                        "split only, as in the paper)")
    p.add_argument("--reuse-models", action="store_true",
                   help="use the baselines already trained in DIR/models instead of training them again")
    p.add_argument("--configs", type=Path, help=f"folder of the paper configs (default: {PAPER_CONFIGS})")
    p.add_argument("--overwrite", action="store_true", help="replace results already in DIR")
    p.add_argument("--compare-only", action="store_true",
                   help="run nothing: rewrite DIR/paper_comparison.md + .csv from the results folders in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_reproduce)


def recompare(out: Path) -> tuple[Path, Path]:
    """Rewrite the comparison of an earlier reproduction from its results folders (no simulation)."""
    if not out.is_dir():
        raise InputError(f"--out {out}: results folder not found")
    record = out / "reproduce.json"
    try:
        info = json.loads(record.read_text())
    except FileNotFoundError:
        raise InputError(f"{record}: not found (written by 'vpi-sumo reproduce')") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"{record}: unreadable ({exc})") from None
    info["stages"] = [s for s in info.get("stages", []) if s.get("name") != "comparison"]
    return write_comparison(out, comparison_rows(out), info)


def cmd_reproduce(args: argparse.Namespace) -> int:
    if args.compare_only:
        md, csv = recompare(args.out)
        print(f"comparison -> {md}, {csv}")
        return 0
    datasets = [d.strip() for d in args.datasets.split(",") if d.strip()] if args.datasets else None
    baselines = [b.strip() for b in args.baselines.split(",") if b.strip()] if args.baselines else None
    plan = Plan.make(args.out, quick=args.quick, datasets=datasets, configs_dir=args.configs,
                     baselines=baselines, cv_folds=args.cv_folds, reuse_models=args.reuse_models)
    rep = run_reproduction(plan, workers=args.workers, overwrite=args.overwrite, progress=not args.quiet)
    print()
    print(summary_table(rep))
    if rep.comparison_md:
        print(f"comparison -> {rep.comparison_md}, {rep.comparison_csv}")
    return 0 if all(s.status != "failed" for s in rep.stages) else 1
