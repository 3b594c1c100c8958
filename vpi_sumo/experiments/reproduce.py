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

import datetime as dt
import json
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vpi_sumo.errors import InputError
from vpi_sumo.files import check_out_dir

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
QUICK_ALPHAS: tuple[str, ...] = ("1.6",)  # beside the uniform (1.0) and adaptive (1.4 / 1.2) controllers
QUICK_MODEL_OVERRIDES: dict[str, dict[str, Any]] = {
    "lstm": {"hidden": 16, "layers": 1, "epochs": 4, "patience": 2},
    "capformer": {"d_model": 32, "heads": 2, "layers": 1, "ff": 64, "head_hidden": 16, "epochs": 4,
                  "patience": 2},
}

# ------------------------------------------------------------------------------------------------ configs


def read_paper_config(name: str, configs_dir: Path | None = None, *, count: int | None = None,
                      alphas: Sequence[str] | None = None, methods: Sequence[str] | None = None,
                      model_dir: Path | None = None) -> ExperimentConfig:
    """Load ``experiments/paper/<name>.toml``, optionally scaled to ``count`` scenarios (the generator keeps
    the strata proportions), restricted to ``methods`` and to the α variants ``alphas``, with the supervised
    methods' ``model_dir`` pointed at ``model_dir``."""
    from vpi_sumo.experiments.config import config_from_dict  # noqa: PLC0415
    from vpi_sumo.files import read_toml  # noqa: PLC0415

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
        keep = {float(a) for a in alphas}
        run = [m for m in run if _variant_alpha(section.get(m, {})) in (None, *keep)]
    if not run:
        raise InputError(f"{path}: methods.run: no method left to run")
    raw["methods"] = {"run": run, **{k: v for k, v in section.items() if k in run}}
    if model_dir is not None:
        for m in run:
            if m in SUPERVISED or raw["methods"].get(m, {}).get("reasoner") in SUPERVISED:
                table = raw["methods"].setdefault(m, {})
                # a command-line path: from the current directory, not from the config's folder
                table.setdefault("options", {})["model_dir"] = str(Path(model_dir).absolute())
    return config_from_dict(raw, base_dir=path.parent, path=path)


def plan_configs(plan: Plan, model_dir: Path | None = None) -> dict[str, ExperimentConfig]:
    """The configs ``plan`` runs, by name: each of its datasets at the plan's scale (Dataset 2 cut to its α
    variants) and, with Dataset 3, the no-pedestrian baseline; the supervised methods read ``model_dir``."""
    configs: dict[str, ExperimentConfig] = {}
    for name in plan.datasets:
        configs[name] = read_paper_config(name, plan.configs_dir, count=plan.counts.get(name),
                                          alphas=plan.alphas if name == "dataset2" else None, model_dir=model_dir)
    if "dataset3" in plan.datasets:
        configs[NO_PEDESTRIAN] = read_paper_config(NO_PEDESTRIAN, plan.configs_dir,
                                                   count=plan.counts.get("dataset3"))
    return configs


def _variant_alpha(table: Any) -> float | None:
    """The child α a method table of dataset2.toml configures (an α-sensitivity variant), else None."""
    alpha = table.get("controller_options", {}).get("alpha", {}) if isinstance(table, dict) else {}
    return float(alpha["child"]) if isinstance(alpha, dict) and "child" in alpha else None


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


def _sweep(config: ExperimentConfig, folder: Path, workers: int, overwrite: bool, resume: bool, progress: bool,
           stage: StageResult, log: Callable[[str], None]) -> None:
    from vpi_sumo.evaluation.report import write_report  # noqa: PLC0415
    from vpi_sumo.experiments.sweep import run_sweep  # noqa: PLC0415

    summary = run_sweep(config, folder, workers=workers, overwrite=overwrite, resume=resume, progress=progress,
                        argv=sys.argv)
    stage.episodes, stage.errors = summary.episodes, summary.errors
    stage.folder = str(folder)
    log(f"{stage.name}: {summary.episodes} episodes ({summary.errors} failed) in {summary.wall_s:.1f} s")
    write_report(folder, scope=config.metrics["ttc_scope"])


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
    """Refuse, before anything runs, a DIR that cannot be written, or one holding results already (unless
    ``overwrite``)."""
    out = check_out_dir(plan.out)
    if overwrite:
        return
    taken = [f for f in plan.folders() if (f / "episodes.csv").exists()]
    if "dataset1" in plan.datasets and not plan.reuse_models and (out / "models" / "metrics.json").exists():
        taken.insert(0, out / "models")
    if taken:
        raise InputError(f"--out {out}: already holds results ({taken[0]}); choose another --out, --resume to "
                         "continue it, or --overwrite")


def run_reproduction(plan: Plan, *, workers: int = 1, overwrite: bool = False, resume: bool = False,
                     progress: bool = True, log: Callable[[str], None] = print) -> Reproduction:
    """Run every stage of ``plan`` and write the comparison; see the module docstring. ``resume``: continue the
    reproduction in ``plan.out`` (each sweep with ``--resume``; trained baselines there are reused)."""
    if workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers}")
    if resume and overwrite:
        raise InputError("--resume and --overwrite: give one of them, not both")
    if resume:
        check_out_dir(plan.out)
        if (plan.out / "models" / "metrics.json").is_file():
            plan = replace(plan, reuse_models=True)
    else:
        check_out(plan, overwrite)
    configs = plan_configs(plan, model_dir=plan.out / "models")  # every config validated before anything runs
    plan.out.mkdir(parents=True, exist_ok=True)
    started = dt.datetime.now(dt.UTC)
    t0 = time.perf_counter()
    results: list[StageResult] = []
    sweep = {"workers": workers, "overwrite": overwrite, "resume": resume, "progress": progress, "log": log}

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

        def audit(stage: StageResult) -> None:
            from vpi_sumo.experiments.audit import run_audit, verdicts  # noqa: PLC0415

            folder = plan.out / "audit"
            folder.mkdir(parents=True, exist_ok=True)
            table = run_audit(d1, workers)
            tmp = folder / "audit.csv.tmp"
            table.round(4).to_csv(tmp, index=False)
            tmp.replace(folder / "audit.csv")
            stage.folder, stage.episodes = str(folder), 2 * len(d1.scenarios)
            stage.detail = "; ".join(verdicts(table))

        trained = _stage("train", results, log, train)
        _stage("dataset1", results, log, run_d1)
        _stage("audit", results, log, audit)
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
        from vpi_sumo.evaluation.comparison import write_comparison  # noqa: PLC0415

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


def _test_ids(out: Path) -> set[str]:
    path = out / "models" / "metrics.json"
    if not path.is_file():
        return set()
    return set(json.loads(path.read_text()).get("split", {}).get("test", []))


def comparison_rows(out: Path) -> pd.DataFrame:
    """The paper comparison (evaluation/comparison.py) over the valid episodes of every results folder in
    ``out``, the supervised baselines scored on the held-out split of ``out/models``."""
    from vpi_sumo.evaluation.comparison import comparison_rows as rows  # noqa: PLC0415
    from vpi_sumo.evaluation.tables import load_episodes  # noqa: PLC0415

    sources = {}
    for folder in Plan(out).folders():
        if (folder / "episodes.csv").is_file():
            sources[folder.name] = load_episodes(folder)[0]
    return rows(sources, test_ids=_test_ids(out) or None)


def summary_table(rep: Reproduction) -> str:
    lines = [f"{'stage':<24}{'status':<9}{'episodes':>9}{'failed':>8}{'wall s':>9}  detail"]
    for s in rep.stages:
        lines.append(f"{s.name:<24}{s.status:<9}{s.episodes:>9}{s.errors:>8}{s.wall_s:>9.1f}  {s.detail}")
    lines.append(f"{'total':<24}{'':<9}{'':>9}{'':>8}{rep.wall_s:>9.1f}")
    return "\n".join(lines)


def recompare(out: Path) -> tuple[Path, Path]:
    """Rewrite the comparison of an earlier reproduction from its results folders (no simulation)."""
    if not out.is_dir():
        raise InputError(f"--out {out}: results folder not found")
    check_out_dir(out)
    record = out / "reproduce.json"
    try:
        info = json.loads(record.read_text())
    except FileNotFoundError:
        raise InputError(f"{record}: not found (written by 'vpi-sumo reproduce')") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"{record}: unreadable ({exc})") from None
    info["stages"] = [s for s in info.get("stages", []) if s.get("name") != "comparison"]
    from vpi_sumo.evaluation.comparison import write_comparison  # noqa: PLC0415

    return write_comparison(out, comparison_rows(out), info)
