"""Result tables from a results directory's ``episodes.csv`` (one row per scenario × method).

``build_tables(results_dir)`` writes CSVs to ``DIR/tables/``:

- ``summary_by_method.csv`` and the stratified ``by_ambiguity.csv``, ``by_age_group.csv``, ``by_dataset.csv``:
  n, intent accuracy / recall (non-yielding) / FNR / false-alarm rate, conflicts, collisions, mean and median
  min TTC, traversal time (yielding / non-yielding / combined), speed-maintenance rate, unnecessary braking,
  fallbacks;
- ``excluded.csv``: episodes with ``error`` filled, which every other table leaves out;
- ``paper_comparison.csv``: our figures beside the paper's (``evaluation.paper``) for the methods present;
- ``alpha_sensitivity.csv``: conflicts per α for α-variant method families (when the results have them).

Rates are percentages (``*_pct``). Definitions: docs/metrics.md.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vpi_sumo.errors import InputError
from vpi_sumo.evaluation import paper
from vpi_sumo.records import AGE_GROUPS, AMBIGUITIES, INTENTS

#: episodes.csv columns fixed by the result format; every one must be present.
EPISODE_COLUMNS: tuple[str, ...] = (
    "scenario_id", "dataset", "method", "seed", "age_group", "intent", "ambiguity", "ego_speed_kmh",
    "ped_speed_mps", "triggered", "pred_intent", "pred_age", "fallback", "min_ttc_s", "conflict", "collision",
    "traversal_time_s", "braked", "false_alarm", "speed_maintained", "alpha", "error",
)
BOOL_COLUMNS: tuple[str, ...] = ("triggered", "fallback", "conflict", "collision", "braked", "false_alarm",
                                 "speed_maintained", "unnecessary_braking")
FLOAT_COLUMNS: tuple[str, ...] = ("min_ttc_s", "traversal_time_s", "alpha", "ego_speed_kmh", "ped_speed_mps")

STRATA: dict[str, str] = {"ambiguity": "by_ambiguity", "age_group": "by_age_group", "dataset": "by_dataset"}

_ALPHA_SUFFIX = re.compile(r"[_\-.]?alpha[_\-=]?(\d+(?:[._]\d+)?)$", re.IGNORECASE)
_ALIASES: dict[str, str] = {
    "rule": "rule_based", "rule_based": "rule_based", "rule-based": "rule_based", "rulebased": "rule_based",
    "rule_brake": "rule_based", "bilstm": "lstm", "lstm": "lstm", "svm": "svm", "capformer": "capformer",
    "vision_only": "vision_only", "kinematics_only": "kinematics_only", "zero_shot": "zero_shot",
    "few_shot": "few_shot", "fewshot": "few_shot", "vlm_vpi": "few_shot", "oracle": "oracle",
}


# ------------------------------------------------------------------------------------------------ loading


def _is_error(value: Any) -> bool:
    return not (pd.isna(value) or str(value).strip() == "")


def load_episodes(results_dir: Path | str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(valid episodes, excluded episodes) of ``DIR/episodes.csv``, typed; bad input is an InputError."""
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise InputError(f"{results_dir}: results directory not found")
    path = results_dir / "episodes.csv"
    if not path.is_file():
        raise InputError(f"{path}: episodes.csv not found")
    try:
        df = pd.read_csv(path, dtype={"scenario_id": str, "dataset": str, "method": str, "error": str},
                         keep_default_na=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: unreadable CSV ({exc.__class__.__name__})") from None
    missing = [c for c in EPISODE_COLUMNS if c not in df.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    errored = df["error"].map(_is_error)
    excluded, df = df[errored].copy(), df[~errored].copy()
    for col in BOOL_COLUMNS + FLOAT_COLUMNS:
        if col in df.columns:
            column = df[col]
            if pd.api.types.is_bool_dtype(column):
                column = column.astype(int)
            elif col in BOOL_COLUMNS and not pd.api.types.is_numeric_dtype(column):
                # tolerate writers that spell booleans out
                column = column.map(lambda v: {"true": 1, "false": 0}.get(str(v).strip().lower(), v))
            values = pd.to_numeric(column, errors="coerce")
            bad = df[col].notna() & values.isna()
            if bad.any():
                raise InputError(f"{path}: column {col} has a non-numeric value {df[col][bad].iloc[0]!r}")
            df[col] = values
    for col, allowed in (("intent", INTENTS), ("pred_intent", INTENTS), ("age_group", AGE_GROUPS),
                         ("ambiguity", AMBIGUITIES)):
        bad = df[col].notna() & ~df[col].isin(allowed)
        if bad.any():
            raise InputError(f"{path}: column {col} has unknown value {df[col][bad].iloc[0]!r} "
                             f"(allowed: {', '.join(allowed)})")
    if df["intent"].isna().any():
        raise InputError(f"{path}: column intent is empty on some rows")
    if "unnecessary_braking" not in df.columns:
        df["unnecessary_braking"] = ((df["braked"] == 1) & (df["intent"] == "yielding")).astype(float)
    df["dataset"] = df["dataset"].fillna("")
    return df.reset_index(drop=True), excluded.reset_index(drop=True)


# ------------------------------------------------------------------------------------------------ metrics


def _pct(num: float, den: float) -> float:
    return float("nan") if den == 0 else 100.0 * num / den


def _mean(s: pd.Series) -> float:
    s = s.dropna()
    return float(s.mean()) if len(s) else float("nan")


def _median(s: pd.Series) -> float:
    s = s.dropna()
    return float(s.median()) if len(s) else float("nan")


def summarize(df: pd.DataFrame) -> dict[str, float]:
    """The table figures of one group of valid episodes (see docs/metrics.md for every definition)."""
    pred = df[df["pred_intent"].notna()]
    ny, y = pred[pred["intent"] == "non_yielding"], pred[pred["intent"] == "yielding"]
    tp = int((ny["pred_intent"] == "non_yielding").sum())
    fn = int((ny["pred_intent"] == "yielding").sum())
    fa = int((y["pred_intent"] == "non_yielding").sum())
    conflicts = int((df["conflict"] == 1).sum())
    yielding_rows = df[df["intent"] == "yielding"]
    return {
        "n": len(df),
        "n_triggered": int((df["triggered"] == 1).sum()),
        "n_predicted": len(pred),
        "accuracy_pct": _pct(int((pred["pred_intent"] == pred["intent"]).sum()), len(pred)),
        "recall_ny_pct": _pct(tp, len(ny)),
        "fnr_pct": _pct(fn, len(ny)),
        "false_alarm_rate_pct": _pct(fa, len(y)),
        "false_negatives": fn,
        "false_alarms": fa,
        "conflicts": conflicts,
        "conflict_rate_pct": _pct(conflicts, len(df)),
        "collisions": int((df["collision"] == 1).sum()),
        "n_min_ttc": int(df["min_ttc_s"].notna().sum()),
        "mean_min_ttc_s": _mean(df["min_ttc_s"]),
        "median_min_ttc_s": _median(df["min_ttc_s"]),
        "traversal_yielding_s": _mean(df.loc[df["intent"] == "yielding", "traversal_time_s"]),
        "traversal_non_yielding_s": _mean(df.loc[df["intent"] == "non_yielding", "traversal_time_s"]),
        "traversal_s": _mean(df["traversal_time_s"]),
        "speed_maintenance_pct": 100.0 * _mean(df["speed_maintained"]),
        "speed_maintenance_yielding_pct": 100.0 * _mean(yielding_rows["speed_maintained"]),
        "unnecessary_braking": int((df["unnecessary_braking"] == 1).sum()),
        "fallbacks": int((df["fallback"] == 1).sum()),
    }


def grouped(df: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """``summarize`` for every group of ``keys`` (empty frame with the key columns when ``df`` is empty)."""
    rows = []
    for values, group in df.groupby(keys, sort=True, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        rows.append({**dict(zip(keys, values, strict=True)), **summarize(group)})
    return pd.DataFrame(rows, columns=None if rows else keys)


# ------------------------------------------------------------------------------------------------ paper


def base_method(method: str) -> str:
    """The method name without an α-variant suffix (``few_shot_alpha1.6`` → ``few_shot``)."""
    return _ALPHA_SUFFIX.sub("", method)


def method_alpha(method: str) -> float | None:
    m = _ALPHA_SUFFIX.search(method)
    return float(m.group(1).replace("_", ".")) if m else None


def paper_method(method: str, overrides: Mapping[str, str] | None = None) -> str | None:
    """The paper's name for one of our methods (a reasoner key, or for Dataset 2 ``uniform``), else None."""
    if overrides and method in overrides:
        return overrides[method]
    name = base_method(method).lower()
    if name.endswith(("_uniform", "-uniform")) or name == "uniform":
        return "uniform"
    name = re.sub(r"[_\-](adaptive|tiered)$", "", name)
    return _ALIASES.get(name)


def dataset_number(label: str) -> int | None:
    """1, 2 or 3 for a dataset label such as ``dataset1``, ``d2`` or ``3`` (the last digit), else None."""
    m = re.search(r"(\d)(?!.*\d)", str(label))
    return int(m.group(1)) if m and m.group(1) in "123" else None


def _row(source: str, metric: str, stratum: str, paper_method_: str, method: str, paper_value: float,
         ours: float, paper_n: int | None = None, ours_n: int | None = None) -> dict[str, Any]:
    def pct(value: float, n: int | None) -> float:
        return float("nan") if n in (None, 0) else 100.0 * value / n  # type: ignore[operator]

    return {"source": source, "metric": metric, "stratum": stratum, "paper_method": paper_method_,
            "method": method, "paper": paper_value, "ours": ours, "paper_n": paper_n, "ours_n": ours_n,
            "paper_pct": pct(paper_value, paper_n), "ours_pct": pct(ours, ours_n)}


def paper_comparison(df: pd.DataFrame, overrides: Mapping[str, str] | None = None) -> pd.DataFrame:
    """Our figures beside the paper's for each method present (rows only where both exist)."""
    rows: list[dict[str, Any]] = []
    df = df.assign(_ds=df["dataset"].map(dataset_number))
    for method, sub in df.groupby("method", sort=True):
        key = paper_method(str(method), overrides)
        if key is None:
            continue
        d1, d2, d3 = (sub[sub["_ds"] == k] for k in (1, 2, 3))
        if key in paper.TABLE3_INTENT and len(d1):
            s = summarize(d1)
            for name, value in zip(("accuracy_pct", "recall_ny_pct", "fnr_pct"), paper.TABLE3_INTENT[key],
                                   strict=True):
                rows.append(_row("Table 3 (Dataset 1)", name, "all", key, str(method), value, s[name]))
        variant = {"rule_based": "rule", "uniform": "uniform", "few_shot": "adaptive"}.get(key)
        if variant and len(d2) and method_alpha(str(method)) is None:
            for age in AGE_GROUPS:
                part = d2[d2["age_group"] == age]
                if not len(part):
                    continue
                s = summarize(part)
                conflicts, fnr, ttc_mean = paper.DATASET2_BY_AGE[age][variant]
                src = "Tables 5-6 (Dataset 2)"
                rows.append(_row(src, "conflicts", age, variant, str(method), conflicts, s["conflicts"],
                                 paper.DATASET2_N_PER_AGE, s["n"]))
                rows.append(_row(src, "fnr_pct", age, variant, str(method), fnr, s["fnr_pct"]))
                rows.append(_row(src, "mean_min_ttc_s", age, variant, str(method), ttc_mean, s["mean_min_ttc_s"]))
        if len(d3):
            s = summarize(d3)
            src = "Tables 9-10 (Dataset 3)"
            n_y = int((d3["intent"] == "yielding").sum())
            if key in paper.DATASET3_CONFLICTS:
                rows.append(_row(src, "conflicts", "all", key, str(method), paper.DATASET3_CONFLICTS[key],
                                 s["conflicts"], paper.DATASET3_N, s["n"]))
            if key in paper.DATASET3_MEDIAN_MIN_TTC_S:
                rows.append(_row(src, "median_min_ttc_s", "all", key, str(method),
                                 paper.DATASET3_MEDIAN_MIN_TTC_S[key], s["median_min_ttc_s"]))
            if key in paper.DATASET3_MEAN_MIN_TTC_S:
                rows.append(_row(src, "mean_min_ttc_s", "all", key, str(method),
                                 paper.DATASET3_MEAN_MIN_TTC_S[key], s["mean_min_ttc_s"]))
            if key in paper.DATASET3_FALSE_ALARMS:
                rows.append(_row(src, "false_alarms", "yielding", key, str(method),
                                 paper.DATASET3_FALSE_ALARMS[key], s["false_alarms"],
                                 paper.DATASET3_YIELDING, n_y))
            if key in paper.DATASET3_TRAVERSAL_S:
                for name, value in zip(("traversal_yielding_s", "traversal_non_yielding_s", "traversal_s"),
                                       paper.DATASET3_TRAVERSAL_S[key], strict=True):
                    rows.append(_row(src, name, "all", key, str(method), value, s[name]))
    columns = ["source", "metric", "stratum", "paper_method", "method", "paper", "ours", "paper_n", "ours_n",
               "paper_pct", "ours_pct"]
    return pd.DataFrame(rows, columns=columns)


# ------------------------------------------------------------------------------------------------ alpha


def alpha_family(method: str) -> str:
    """Methods ``X``, ``X_uniform``, ``X_adaptive`` and ``X_alpha<value>`` form one α family ``X``."""
    name = base_method(method)
    return re.sub(r"[_\-](uniform|adaptive|tiered)$", "", name)


def alpha_sensitivity(df: pd.DataFrame) -> pd.DataFrame:
    """Conflicts per (family, age group, α) for families that ran more than one α for some age group.

    The α of an episode is the ``alpha`` column (the α in force); rule-based methods are left out.
    """
    df = df[df["alpha"].notna()].copy()
    df["family"] = df["method"].map(alpha_family)
    df = df[df["family"].map(lambda m: paper_method(m) != "rule_based").astype(bool)]
    df["alpha"] = df["alpha"].round(3)
    rows = []
    for (family, age), part in df.groupby(["family", "age_group"], sort=True):
        if part["alpha"].nunique() < 2:
            continue
        for alpha, group in part.groupby("alpha", sort=True):
            conflicts = int((group["conflict"] == 1).sum())
            paper_conf = paper.ALPHA_SENSITIVITY_CONFLICTS.get(str(age), {}).get(float(alpha))
            rows.append({
                "family": family, "age_group": age, "alpha": float(alpha), "methods": ",".join(sorted(
                    group["method"].unique())), "n": len(group), "conflicts": conflicts,
                "conflict_rate_pct": _pct(conflicts, len(group)),
                "paper_conflicts": paper_conf,
                "paper_conflict_rate_pct": None if paper_conf is None else _pct(paper_conf,
                                                                                   paper.DATASET2_N_PER_AGE),
            })
    return pd.DataFrame(rows, columns=["family", "age_group", "alpha", "methods", "n", "conflicts",
                                       "conflict_rate_pct", "paper_conflicts", "paper_conflict_rate_pct"])


# ------------------------------------------------------------------------------------------------ writing


def excluded_table(excluded: pd.DataFrame) -> pd.DataFrame:
    if not len(excluded):
        return pd.DataFrame(columns=["method", "n_excluded", "example_error"])
    return (excluded.groupby("method", sort=True)
            .agg(n_excluded=("error", "size"), example_error=("error", "first")).reset_index())


def build_tables(results_dir: Path | str, paper_overrides: Mapping[str, str] | None = None) -> dict[str, Path]:
    """Write every table CSV to ``DIR/tables/``; returns {table name: path}."""
    results_dir = Path(results_dir)
    df, excluded = load_episodes(results_dir)
    tables: dict[str, pd.DataFrame] = {}
    summary = grouped(df, ["method"]) if len(df) else pd.DataFrame(columns=["method"])
    excl = excluded_table(excluded)
    if len(summary):
        summary = summary.merge(excl[["method", "n_excluded"]], on="method", how="left")
        summary["n_excluded"] = summary["n_excluded"].fillna(0).astype(int)
    tables["summary_by_method"] = summary
    for column, name in STRATA.items():
        tables[name] = grouped(df[df[column].notna() & (df[column] != "")], ["method", column]) if len(df) \
            else pd.DataFrame(columns=["method", column])
    tables["excluded"] = excl
    tables["paper_comparison"] = paper_comparison(df, paper_overrides) if len(df) else paper_comparison(
        df.assign(dataset=pd.Series(dtype=str)))
    tables["alpha_sensitivity"] = alpha_sensitivity(df)
    out_dir = results_dir / "tables"
    out_dir.mkdir(exist_ok=True)
    paths = {}
    for name, table in tables.items():
        path = out_dir / f"{name}.csv"
        table.replace([np.inf, -np.inf], np.nan).round(4).to_csv(path, index=False)
        paths[name] = path
    return paths
