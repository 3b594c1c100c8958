"""`vpi-sumo bench-reproduction`: the least time the paper reproduction can take here, stage by stage.

Every episode of ``vpi-sumo reproduce`` is a SUMO simulation of its scenario, so no implementation of the method
can run a stage faster than SUMO driving the same scenarios alone (the bench's phase (a): the world exactly as a
sweep builds it, no perception, reasoning or control), once per episode, spread over the workers. This command
measures that for each scenario of each stage's config (the least of ``--repeats`` runs) and weights it by the
number of episodes the stage runs of the scenario (its methods; the audit runs every scenario twice, the buffer
collection once). The supervised
baselines' fits add their own work (``models/metrics.json`` of an earlier reproduction records their seconds);
the floor counts them as if they ran on all the workers at once beside nothing else.

With ``--against DIR`` (a finished ``vpi-sumo reproduce --out DIR``) each stage's measured wall time is printed
beside its floor. The bound assumes perfect packing: the stages' SUMO time spread evenly over ``--workers`` cores
and the fits overlapping nothing else would beat it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vpi_sumo.errors import InputError
from vpi_sumo.experiments.pool import EpisodePool

#: the issue target the floor is set against (issue 13: the whole reproduction on two cores)
TARGET_REPRODUCTION_S = 120.0


@dataclass(frozen=True)
class StageLoad:
    """One stage of the reproduction: its config, and how many episodes it runs of each scenario."""

    name: str
    config: str  # key of the configs dict
    per_scenario: int  # episodes of each scenario (methods, or 2 for the audit's two presets)
    subset: int | None = None  # only this many scenarios (the supervised methods' held-out split)


def stage_loads(configs: dict[str, Any], supervised: Sequence[str], test_size: int) -> list[StageLoad]:
    """The stages ``run_reproduction`` runs for ``configs`` (dataset name -> ExperimentConfig), in its order."""
    loads: list[StageLoad] = []
    if "dataset1" in configs:
        methods = configs["dataset1"].methods
        plain = sum(m.reasoner not in supervised for m in methods)
        learned = len(methods) - plain
        # the train stage's episodes are the buffer collection (its fits come from metrics.json)
        loads += [StageLoad("train", "dataset1", 1), StageLoad("dataset1", "dataset1", plain),
                  StageLoad("audit", "dataset1", 2)]
        if learned:
            loads.append(StageLoad("dataset1_supervised", "dataset1", learned, subset=test_size))
    for name in ("dataset2", "dataset3", "dataset3_no_pedestrian"):
        if name in configs:
            loads.append(StageLoad(name, name, len(configs[name].methods)))
    return loads


def floor_seconds(times: Sequence[float], load: StageLoad, workers: int) -> tuple[int, float]:
    """(episodes, seconds on ``workers`` cores) of a stage whose scenarios take ``times`` seconds alone each; a
    subset is charged at the mean scenario's time."""
    if not times:
        return 0, 0.0
    if load.subset is None:
        n, total = len(times), sum(times)
    else:
        n = min(load.subset, len(times))
        total = n * sum(times) / len(times)
    return n * load.per_scenario, total * load.per_scenario / workers


def _alone(runner: Any, indices: list[int]) -> list[tuple[int, float]]:
    """SUMO alone on the given scenarios of the worker's config: (index, seconds) each."""
    out = []
    for i in indices:
        start = time.perf_counter()
        runner.run(runner.config.scenarios[i], runner.config.methods[0].name, closed_loop=False)
        out.append((i, time.perf_counter() - start))
    return out


def measure_alone(config: Any, workers: int, repeats: int = 3) -> list[float]:
    """Seconds of each scenario of ``config`` with SUMO alone, in scenario order: the least of ``repeats``
    passes (one pool; a first episode per worker, untimed, warms its caches)."""
    n = len(config.scenarios)
    best = [float("inf")] * n
    with EpisodePool(config, workers) as pool:
        pool.map(_alone, [[i % n] for i in range(pool.size)])
        for r in range(repeats):  # each pass deals the scenarios to the workers in another order
            order = list(range(n))[r % n:] + list(range(n))[:r % n]
            for chunk in pool.map(_alone, [order[w::pool.size] for w in range(pool.size)]):
                for i, seconds in chunk:
                    best[i] = min(best[i], seconds)
    return best


def _measured(against: Path | None) -> tuple[dict[str, float], float | None, float | None]:
    """From a finished reproduction: stage -> wall seconds, the whole run's seconds, the fits' seconds."""
    if against is None:
        return {}, None, None
    path = against / "reproduce.json"
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
        stages = {s["name"]: float(s["wall_s"]) for s in info["stages"]}
        total = float(info["wall_s"])
    except FileNotFoundError:
        raise InputError(f"--against: {path} not found (give the --out folder of a finished reproduce)") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(f"--against: {path}: not a reproduce.json ({exc})") from None
    fits = None
    metrics = against / "models" / "metrics.json"
    if metrics.is_file():
        try:
            models = json.loads(metrics.read_text(encoding="utf-8"))["models"]
            fits = sum(float(m["train_seconds"]) for m in models.values())
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(f"--against: {metrics}: not a metrics file of the baselines ({exc})") from None
    return stages, total, fits


def run_reproduction_floor(*, workers: int = 2, against: Path | None = None, quick: bool = False,
                           configs_dir: Path | None = None, repeats: int = 3) -> dict[str, Any]:
    """Measure and print the floor (see the module docstring); returns the figures."""
    if repeats < 1:
        raise InputError("--repeats: must be at least 1")
    from vpi_sumo.baselines.protocol import TEST_FRACTION  # noqa: PLC0415
    from vpi_sumo.experiments.reproduce import SUPERVISED, Plan, plan_configs  # noqa: PLC0415

    measured, measured_total, fits = _measured(against)
    configs = plan_configs(Plan.make(Path("."), quick=quick, configs_dir=configs_dir))
    n1 = len(configs["dataset1"].scenarios)
    loads = stage_loads(configs, SUPERVISED, round(TEST_FRACTION * n1))
    times = {name: measure_alone(cfg, workers, repeats) for name, cfg in configs.items()}
    rows = []
    for load in loads:
        episodes, floor = floor_seconds(times[load.config], load, workers)
        # the train stage collects the buffers, then fits: the fits' work spread over the workers (perfect packing)
        fit_share = (fits or 0.0) / workers if load.name == "train" else 0.0
        rows.append({"stage": load.name, "episodes": episodes, "sumo_alone_floor_s": floor,
                     "floor_s": floor + fit_share, "measured_s": measured.get(load.name)})
    figures: dict[str, Any] = {
        "workers": workers, "quick": quick, "repeats": repeats, "stages": rows,
        "episodes": sum(r["episodes"] for r in rows),
        "sumo_alone_floor_s": sum(r["sumo_alone_floor_s"] for r in rows),
        "fits_s": fits, "measured_s": measured_total,
    }
    figures["floor_s"] = sum(r["floor_s"] for r in rows)
    print(format_floor(figures))
    return figures


def format_floor(f: dict[str, Any]) -> str:
    lines = [f"vpi-sumo bench-reproduction: SUMO alone over every episode of the reproduction"
             f"{' (--quick)' if f['quick'] else ''}, {f['workers']} workers, each scenario the least of "
             f"{f['repeats']} runs",
             f"  {'stage':<24} {'episodes':>8} {'SUMO alone':>11} {'floor':>9} {'measured':>9} {'/ floor':>7}"]
    for r in f["stages"]:
        m = r["measured_s"]
        ratio = f"{m / r['floor_s']:6.2f}x" if m and r["floor_s"] else "      -"
        lines.append(f"  {r['stage']:<24} {r['episodes']:>8} {r['sumo_alone_floor_s']:>9.1f} s "
                     f"{r['floor_s']:>7.1f} s {'' if m is None else f'{m:7.1f} s':>9} {ratio}")
    m = f["measured_s"]
    lines.append(f"  {'whole reproduction':<24} {f['episodes']:>8} {f['sumo_alone_floor_s']:>9.1f} s "
                 f"{f['floor_s']:>7.1f} s {'' if m is None else f'{m:7.1f} s':>9}"
                 + (f" {m / f['floor_s']:6.2f}x" if m and f["floor_s"] else ""))
    if f["fits_s"] is not None:
        lines.append(f"  the train stage's floor holds the baselines' fits (models/metrics.json: "
                     f"{f['fits_s']:.1f} s) spread over the {f['workers']} workers")
    else:
        lines.append("  the baselines' fits are not counted (no --against folder with models/metrics.json)")
    if not f["quick"]:
        above = f["floor_s"] > TARGET_REPRODUCTION_S
        lines.append(f"  target <= {TARGET_REPRODUCTION_S:.0f} s: " + (
            "below the floor: out of reach here without changing the episodes or the models" if above else
            f"{TARGET_REPRODUCTION_S / f['floor_s']:.2f}x the floor: every part of the pipeline but SUMO and "
            "the fits would have to cost at most that much more"))
    return "\n".join(lines)
