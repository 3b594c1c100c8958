"""Result figures (matplotlib, Agg backend), written to ``DIR/figures/``.

- ``fig5_min_ttc.png`` (paper Fig. 5): violin of the per-episode minimum TTC per method with median,
  quartiles and mean, beside the histograms, and the 2.0 s conflict line;
- ``fig6_ttc_over_time.png`` (paper Fig. 6): TTC over time around the trigger for correctly classified
  non-yielding encounters (rule-based vs few-shot when both ran, else the methods present), one thin curve
  per run, the ensemble mean, the trigger zone shaded and the 2.0 s line;
- ``alpha_sensitivity.png``: conflict rate against α per age group, beside the paper's Dataset 2 figures,
  when the results hold α-variant methods.

TTC above ``ttc_cap_s`` (10 s) is drawn at the cap: a slowly closing gap gives arbitrarily large TTC values
that say nothing about safety and would flatten the plots. Statistics printed on the figures use raw values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from vpi_sumo.errors import InputError  # noqa: E402
from vpi_sumo.evaluation.comparison import alpha_sensitivity, paper_key  # noqa: E402
from vpi_sumo.evaluation.metrics import CONFLICT_TTC_S, episode_ttc  # noqa: E402
from vpi_sumo.evaluation.tables import load_episodes  # noqa: E402
from vpi_sumo.evaluation.trajectory import read_trajectory, trajectory_path  # noqa: E402
from vpi_sumo.perception.trigger import TRIGGER_RADIUS_M  # noqa: E402

TTC_CAP_S = 10.0

#: Display order and labels of the paper's configurations (Table 3), then the project's extras.
METHOD_ORDER: tuple[str, ...] = ("rule_based", "svm", "lstm", "capformer", "vision_only", "kinematics_only",
                                 "zero_shot", "few_shot", "uniform", "oracle")
METHOD_LABELS: dict[str, str] = {
    "rule_based": "Rule-based", "svm": "SVM", "lstm": "BiLSTM", "capformer": "CAPformer",
    "vision_only": "Vision-only", "kinematics_only": "Kinematics-only", "zero_shot": "Zero-shot",
    "few_shot": "Few-shot (VLM-VPI)", "uniform": "Uniform α = 1", "oracle": "Oracle (upper bound)",
}
_PALETTE = ("#4C72B0", "#DD8452", "#55A868", "#C44E52", "#8172B3", "#937860", "#DA8BC3", "#8C8C8C",
            "#CCB974", "#64B5CD")
_CONFLICT_COLOR = "#B22222"


def _style() -> None:
    plt.rcParams.update({
        "figure.dpi": 100, "savefig.dpi": 150, "font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10,
        "axes.spines.top": False, "axes.spines.right": False, "axes.grid": True, "grid.alpha": 0.3,
        "grid.linewidth": 0.6, "legend.frameon": False, "font.family": "DejaVu Sans",
    })


def ordered_methods(methods: Sequence[str]) -> list[str]:
    """Methods in the paper's order (by their paper configuration), unknown names last, alphabetically."""
    def key(m: str) -> tuple[int, str]:
        p = paper_key(m)
        return (METHOD_ORDER.index(p) if p in METHOD_ORDER else len(METHOD_ORDER), m)

    return sorted(set(methods), key=key)


def method_label(method: str) -> str:
    p = paper_key(method)
    if p in METHOD_LABELS and p != "uniform" and method == p:
        return METHOD_LABELS[p]
    return method


def method_colors(methods: Sequence[str]) -> dict[str, str]:
    return {m: _PALETTE[i % len(_PALETTE)] for i, m in enumerate(ordered_methods(methods))}


# ----------------------------------------------------------------------------------------------- Figure 5


def figure5(df: pd.DataFrame, out: Path, ttc_cap_s: float = TTC_CAP_S,
            conflict_ttc_s: float = CONFLICT_TTC_S) -> Path | None:
    """Violin + histogram of the per-episode min TTC per method. None when no episode has a min TTC."""
    has_ttc = df.groupby("method")["min_ttc_s"].apply(lambda s: bool(s.notna().any()))
    methods = [m for m in ordered_methods(df["method"].unique()) if has_ttc[m]]
    if not methods:
        return None
    _style()
    colors = method_colors(df["method"].unique())
    raw = {m: df.loc[df["method"] == m, "min_ttc_s"].dropna().to_numpy(float) for m in methods}
    shown = {m: np.minimum(v, ttc_cap_s) for m, v in raw.items()}
    undefined = {m: int(df.loc[df["method"] == m, "min_ttc_s"].isna().sum()) for m in methods}

    top = min(ttc_cap_s, max(4.0, max(float(v.max()) for v in shown.values()))) * 1.08
    width = max(10.0, 5.5 + 1.1 * len(methods))
    fig, (ax_v, ax_h) = plt.subplots(1, 2, figsize=(width, 5.0), gridspec_kw={"width_ratios": [1.7, 1.0]},
                                     layout="constrained")
    positions = np.arange(1, len(methods) + 1)
    parts = ax_v.violinplot([shown[m] if len(shown[m]) > 1 else np.repeat(shown[m], 2) for m in methods],
                            positions=positions, widths=0.8, showextrema=False)
    for body, m in zip(parts["bodies"], methods, strict=True):
        body.set_facecolor(colors[m])
        body.set_edgecolor("#333333")
        body.set_linewidth(0.6)
        body.set_alpha(0.55)
    for x, m in zip(positions, methods, strict=True):
        q1, med, q3 = np.percentile(shown[m], [25, 50, 75])
        ax_v.vlines(x, q1, q3, color="#222222", linewidth=5, zorder=3)
        ax_v.scatter([x], [med], s=28, color="white", edgecolor="#222222", zorder=4)
        ax_v.scatter([x], [min(raw[m].mean(), ttc_cap_s)], marker="D", s=26, color=colors[m],
                     edgecolor="black", zorder=4)
        ax_v.annotate(f"median {np.median(raw[m]):.2f} s\nmean {raw[m].mean():.2f} s", (x, top * 1.01),
                      ha="center", va="bottom", fontsize=7.5, color="#333333", annotation_clip=False)
    # legend proxies in neutral colours (the markers themselves take each method's colour)
    ax_v.scatter([], [], s=28, color="white", edgecolor="#222222", label="median")
    ax_v.scatter([], [], marker="D", s=26, color="#BBBBBB", edgecolor="black", label="mean")
    ax_v.vlines([], 0, 0, color="#222222", linewidth=5, label="interquartile range")
    ax_v.axhline(conflict_ttc_s, color=_CONFLICT_COLOR, linestyle="--", linewidth=1.2,
                 label=f"conflict threshold ({conflict_ttc_s:.1f} s)")
    ax_v.set_xticks(positions)
    crowded = len(methods) > 5  # long names on two lines (at a space or before a bracket), then the count
    ax_v.set_xticklabels([(method_label(m).replace(" (", "\n(", 1) if crowded else method_label(m))
                          + f"\n(n = {len(raw[m])})" for m in methods], fontsize=8.5)
    ax_v.set_ylim(0.0, top)
    ax_v.set_xlim(0.4, len(methods) + 0.6)
    ax_v.set_ylabel("minimum TTC per episode (s)")
    ax_v.set_title("Distribution of minimum TTC", pad=30)
    ax_v.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=4, fontsize=8)
    ax_v.grid(axis="x", visible=False)
    n_undef = sum(undefined.values())
    if n_undef:
        notes = ", ".join(f"{method_label(m)} {undefined[m]}" for m in methods if undefined[m])
        fig.text(0.01, -0.02, f"Episodes without a defined TTC (gap never closing on the path) are not shown: "
                 f"{notes}.", fontsize=7.5, color="#555555", ha="left", va="top")

    step = 0.25 if top <= 5.0 else 0.5
    bins = np.arange(0.0, min(ttc_cap_s, top) + step, step)
    for m in methods:
        ax_h.hist(shown[m], bins=bins, histtype="stepfilled", alpha=0.18, color=colors[m])
        ax_h.hist(shown[m], bins=bins, histtype="step", linewidth=1.4, color=colors[m], label=method_label(m))
    ax_h.axvline(conflict_ttc_s, color=_CONFLICT_COLOR, linestyle="--", linewidth=1.2)
    capped = any((v >= ttc_cap_s).any() for v in raw.values())
    ax_h.set_xlabel("minimum TTC (s)" + (f"; values > {ttc_cap_s:g} s in the last bin" if capped else ""))
    ax_h.set_ylabel("episodes")
    ax_h.set_title("Histogram", pad=30)
    ax_h.legend(fontsize=8, loc="upper right")
    fig.suptitle("Minimum time-to-collision per configuration", fontsize=12, fontweight="bold")
    path = out / "fig5_min_ttc.png"
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------------------------- Figure 6


def _fig6_methods(df: pd.DataFrame) -> list[str]:
    correct = df[(df["intent"] == "non_yielding") & (df["pred_intent"] == "non_yielding")]
    present = ordered_methods(correct["method"].unique())
    keyed = {paper_key(m): m for m in reversed(present)}
    if "rule_based" in keyed and "few_shot" in keyed:
        return [keyed["rule_based"], keyed["few_shot"]]
    return present[:4]


def _run_curve(path: Path, scope: str, ttc_cap_s: float) -> tuple[np.ndarray, np.ndarray, float] | None:
    steps = read_trajectory(path)
    trig = next((i for i, s in enumerate(steps) if s.triggered), None)
    if trig is None:
        return None
    t0 = steps[trig].t
    series = episode_ttc(steps, scope)
    t = np.array([s.t - t0 for s in steps])
    y = np.array([np.nan if v is None else min(v, ttc_cap_s) for v in series])
    # the ego leaves the zone at junction egress, or once the gap is opening again beyond the radius
    exit_t = next((b.t - t0 for a, b in zip(steps[trig:-1], steps[trig + 1:], strict=True)
                   if not b.in_junction or (b.state.distance >= TRIGGER_RADIUS_M
                                            and b.state.distance > a.state.distance)), steps[-1].t - t0)
    return t, y, exit_t


def figure6(df: pd.DataFrame, results_dir: Path, out: Path, scope: str = "corridor",
            ttc_cap_s: float = TTC_CAP_S, conflict_ttc_s: float = CONFLICT_TTC_S,
            window_s: tuple[float, float] = (-3.0, 8.0)) -> tuple[Path | None, int]:
    """TTC over time for correctly classified non-yielding runs; returns (path or None, missing files)."""
    methods = _fig6_methods(df)
    curves: dict[str, list[tuple[np.ndarray, np.ndarray, float]]] = {}
    missing = 0
    for m in methods:
        rows = df[(df["method"] == m) & (df["intent"] == "non_yielding") & (df["pred_intent"] == "non_yielding")]
        for sid in rows["scenario_id"]:
            path = trajectory_path(results_dir, str(sid), m)
            if not path.is_file():
                missing += 1
                continue
            curve = _run_curve(path, scope, ttc_cap_s)
            if curve is not None:
                curves.setdefault(m, []).append(curve)
    methods = [m for m in methods if curves.get(m)]
    if not methods:
        return None, missing
    _style()
    colors = method_colors(df["method"].unique())
    fig, axes = plt.subplots(1, len(methods), figsize=(5.2 * len(methods) + 0.6, 4.6), sharey=True,
                             squeeze=False, layout="constrained")
    # the window shrinks to the data, within window_s
    lo = max(window_s[0], min(float(c[0][0]) for m in methods for c in curves[m]))
    hi = min(window_s[1], max(float(c[0][-1]) for m in methods for c in curves[m]))
    hi = max(hi, lo + 1.0)
    dt = min(float(np.median(np.diff(c[0]))) for m in methods for c in curves[m] if len(c[0]) > 1) \
        if any(len(c[0]) > 1 for m in methods for c in curves[m]) else 0.05
    grid = np.arange(lo, hi + dt / 2, dt)
    for ax, m in zip(axes[0], methods, strict=True):
        runs = curves[m]
        exit_median = float(np.median([c[2] for c in runs]))
        ax.axvspan(0.0, min(exit_median, hi), color="#F2C14E", alpha=0.18, lw=0,
                   label=f"trigger zone (d < {TRIGGER_RADIUS_M:g} m, median span)")
        ax.axvline(0.0, color="#8C6D1F", linewidth=0.9, linestyle=":")
        stack = np.full((len(runs), len(grid)), np.nan)
        for k, (t, y, _) in enumerate(runs):
            ax.plot(t, y, color=colors[m], linewidth=0.7, alpha=0.35)
            idx = np.rint((t - lo) / dt).astype(int)
            ok = (idx >= 0) & (idx < len(grid))
            stack[k, idx[ok]] = y[ok]
        counts = np.sum(~np.isnan(stack), axis=0)
        sums = np.nansum(stack, axis=0)
        # the mean is drawn only where at least a fifth of the runs have a defined TTC
        mean = np.where(counts >= max(1, math.ceil(0.2 * len(runs))), sums / np.maximum(counts, 1), np.nan)
        ax.plot(grid, mean, color="black", linewidth=2.0, label="ensemble mean")
        ax.plot([], [], color="#777777", linewidth=0.9, alpha=0.7, label="single runs")
        ax.axhline(conflict_ttc_s, color=_CONFLICT_COLOR, linestyle="--", linewidth=1.2,
                   label=f"conflict threshold ({conflict_ttc_s:.1f} s)")
        ax.set_xlim(lo, hi)
        ax.set_ylim(0.0, ttc_cap_s)
        ax.set_xlabel("time since trigger (s)")
        ax.set_title(f"{method_label(m)}  ({len(runs)} run{'s' if len(runs) != 1 else ''})")
    axes[0][0].set_ylabel(f"TTC (s), capped at {ttc_cap_s:g} s")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8.5)
    fig.suptitle("TTC over time, correctly classified non-yielding encounters", fontsize=12, fontweight="bold")
    path = out / "fig6_ttc_over_time.png"
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path, missing


# ----------------------------------------------------------------------------------------------- alpha


def figure_alpha(df: pd.DataFrame, out: Path) -> Path | None:
    """Conflict rate vs the α each tiered method applied, per age group, with the paper's Dataset 2 points."""
    table = alpha_sensitivity(df)
    if not len(table):
        return None
    _style()
    ages = [a for a in ("child", "adult", "senior") if a in set(table["age_group"])]
    fig, axes = plt.subplots(1, len(ages), figsize=(4.6 * len(ages) + 0.4, 3.9), sharey=True, squeeze=False,
                             layout="constrained")
    colors = method_colors(table["method"].unique())
    for ax, age in zip(axes[0], ages, strict=True):
        part = table[table["age_group"] == age].sort_values("alpha")
        for family, line in part.groupby("family", sort=True):
            ax.plot(line["alpha"], line["conflict_rate_pct"], color="#333333", linewidth=1.0,
                    label=f"ours ({family})" if family != "all" else "ours")
        for _, r in part.iterrows():
            ax.plot(r["alpha"], r["conflict_rate_pct"], marker="o", linestyle="", color=colors[r["method"]],
                    label=r["method"])
            ax.annotate(f"{int(r['conflicts'])}/{int(r['n'])}", (r["alpha"], r["conflict_rate_pct"]),
                        textcoords="offset points", xytext=(0, 6), ha="center", fontsize=7.5)
        paper_rows = part.dropna(subset=["paper_conflict_rate_pct"]).drop_duplicates("alpha")
        if len(paper_rows):
            ax.plot(paper_rows["alpha"], paper_rows["paper_conflict_rate_pct"], marker="s", linestyle="--",
                    color="#777777", label="paper (Dataset 2, n = 60)")
        ax.set_title(age.capitalize())
        ax.set_xlabel("α in force")
        ax.set_xticks(sorted(set(part["alpha"]) | set(paper_rows["alpha"])))
        ax.legend(fontsize=7)
    # one shared scale for every panel (setting only the bottom would freeze it at the first panel's data)
    rates = pd.concat([table["conflict_rate_pct"], table["paper_conflict_rate_pct"]]).dropna()
    axes[0][0].set_ylim(0.0, max(10.0, float(rates.max()) * 1.15))
    axes[0][0].set_ylabel("conflict rate (% of episodes)")
    fig.suptitle("Sensitivity of conflicts to the demographic scale α", fontsize=12, fontweight="bold")
    path = out / "alpha_sensitivity.png"
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def build_figures(results_dir: Path | str, scope: str = "corridor") -> dict[str, Path | int]:
    """Write every figure the results allow to ``DIR/figures/``; returns {name: path} plus the count of
    trajectory files Figure 6 could not find (``missing_trajectories``)."""
    if scope not in ("corridor", "all"):
        raise InputError(f"ttc_scope: must be corridor or all, got {scope!r}")
    results_dir = Path(results_dir)
    df, _ = load_episodes(results_dir)
    out = results_dir / "figures"
    out.mkdir(exist_ok=True)
    made: dict[str, Path | int] = {}
    if len(df):
        if (p := figure5(df, out)) is not None:
            made["fig5_min_ttc"] = p
        p6, missing = figure6(df, results_dir, out, scope)
        if p6 is not None:
            made["fig6_ttc_over_time"] = p6
        made["missing_trajectories"] = missing
        if (pa := figure_alpha(df, out)) is not None:
            made["alpha_sensitivity"] = pa
    return made
