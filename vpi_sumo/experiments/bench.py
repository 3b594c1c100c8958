"""`vpi-sumo bench`: what a sweep costs against SUMO driving the same scenarios alone.

The workload is a config's own (default: paper Dataset 3, 200 scenarios, ``few_shot``, the config's outputs:
trajectories on). All warm phases run in the same worker processes of one pool, alternately ``repeats`` times;
the times are their medians and each ratio is the median of the ratios within one repeat (a slow spell of a
shared machine then moves both sides of a ratio, not whichever phase it fell on):

(a) **SUMO alone**: each episode's world exactly as a sweep builds it - SUMO, the ego on SUMO's driver, the
    pedestrian's script puppeting the SUMO person - with no perception, trigger, reasoning or control;
(b) **the loop without vision**: the method's closed loop (perception, trigger, reasoner, controller) with its
    describer removed, so no frame is rendered or described (the reasoner then reads only the kinematic log);
(c) **the full pipeline**: the episode exactly as ``vpi-sumo run`` runs it, per-episode files written.

Then, cold, ``vpi-sumo run CONFIG --methods METHOD`` itself in a fresh process (start-up, loading, pre-flight,
workers, writing the results folder: everything a user waits for), against the mean of the (a) run just
before it and one more just after it. Python caches the package's compiled modules at a first run and reads
them at every later one; where the environment forbids writing that cache (``PYTHONDONTWRITEBYTECODE``), every
process compiles the package afresh, so the bench times the cold run both ways: without the cache, then with it
written once (``compile_package``), as a user's every run after the first has it. Per-stage milliseconds come
from the episode loop's own clocks (``EpisodeOutput.timings``); peak RSS is each worker's ``ru_maxrss``.
"""

from __future__ import annotations

import dataclasses
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vpi_sumo.errors import InputError
from vpi_sumo.experiments.config import ExperimentConfig, load_config
from vpi_sumo.experiments.episode import STAGES
from vpi_sumo.experiments.pool import EpisodePool
from vpi_sumo.simulation.network import REPO_ROOT

PACKAGE_DIR = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG = REPO_ROOT / "experiments" / "paper" / "dataset3.toml"
DEFAULT_METHOD = "few_shot"
#: issue targets the bench reports against
TARGET_PIPELINE_RATIO = 2.0  # `vpi-sumo run` (cold, start-up included) / SUMO alone
TARGET_LOOP_RATIO = 1.15  # the loop without vision / SUMO alone
TARGET_FRAME_MS = 6.0  # render + describe per 1280x720 frame
NO_VISION = "__no_vision"


def bench_config(config_path: Path | None, method: str, episodes: int | None) -> ExperimentConfig:
    """The config to measure, cut to ``method`` (plus its no-vision twin) and the first ``episodes`` scenarios."""
    config = load_config(config_path or DEFAULT_CONFIG)
    specs = {m.name: m for m in config.methods}
    if method not in specs:
        raise InputError(f"--method: '{method}' is not a method of {config.path} (known: {', '.join(specs)})")
    spec = specs[method]
    twin = dataclasses.replace(spec, name=method + NO_VISION, vision=None, vision_config={})
    config.methods = [spec, twin]
    if episodes is not None:
        if episodes < 1:
            raise InputError("--episodes: must be at least 1")
        config.scenarios = config.scenarios[:episodes]
    return config


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux reports KiB


def _chunk(runner: Any, job: tuple[str, list[int], str | None]) -> dict[str, Any]:
    """One worker's share of a phase: episodes, steps, decisions, stage seconds, its pid and peak RSS."""
    from vpi_sumo.experiments.sweep import run_task  # noqa: PLC0415

    phase, indices, out_dir = job
    cfg = runner.config
    method = cfg.methods[0].name
    steps = decisions = 0
    stages = dict.fromkeys((*STAGES, "writing"), 0.0)
    for i in indices:
        sc = cfg.scenarios[i]
        if phase == "full":
            result = run_task(runner, (i, sc, method, Path(out_dir) if out_dir else None))
            if result.row.get("error"):
                raise RuntimeError(f"{sc.id}: {result.row['error']}")
            for k, v in result.timings.items():
                stages[k] += v
            steps += result.n_steps
            decisions += len(result.decisions)
            continue
        out = runner.run(sc, method + NO_VISION if phase == "no_vision" else method, closed_loop=phase != "alone")
        steps += out.n_steps
        decisions += len(out.decisions)
    return {"episodes": len(indices), "steps": steps, "decisions": decisions, "stages": stages,
            "pid": os.getpid(), "rss_mb": _peak_rss_mb()}


def _phase(pool: EpisodePool, n: int, phase: str, out_dir: Path | None = None) -> tuple[float, list[dict]]:
    chunks = [(phase, list(range(n))[w::pool.size], str(out_dir) if out_dir else None) for w in range(pool.size)]
    start = time.perf_counter()
    results = pool.map(_chunk, chunks)
    return time.perf_counter() - start, results


def _cold_run(config_path: Path, method: str, workers: int, episodes: int | None) -> tuple[float, float]:
    """``vpi-sumo run`` in a fresh interpreter, as a user types it: (wall seconds, peak RSS MB of its largest
    process, workers included)."""
    with tempfile.TemporaryDirectory(prefix="vpi-sumo-bench-run-") as tmp:
        cmd = [sys.executable, "-m", "vpi_sumo", "run", str(config_path), "--methods", method,
               "--workers", str(workers), "--out", str(Path(tmp) / "run")]
        if episodes is not None:
            cmd += ["--limit", str(episodes)]
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise RuntimeError(f"vpi-sumo run failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
        rss = max(before, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024.0
    return wall, rss


def package_bytecode() -> list[Path]:
    """This interpreter's cached bytecode files of the package's modules."""
    tag = sys.implementation.cache_tag
    return sorted(p for p in PACKAGE_DIR.rglob(f"__pycache__/*.{tag}.pyc"))


def clear_package_bytecode() -> None:
    """Remove the package's bytecode cache: in an environment that never writes one (``PYTHONDONTWRITEBYTECODE``)
    its natural state."""
    for path in package_bytecode():
        path.unlink()


def compile_package() -> None:
    """Write the package's bytecode cache, as Python does at a first run where writing it is allowed (here the
    environment forbids it: ``PYTHONDONTWRITEBYTECODE``; Python still reads a cache that is there)."""
    import compileall  # noqa: PLC0415

    compileall.compile_dir(PACKAGE_DIR, quiet=1)


def run_bench(*, episodes: int | None = None, workers: int = 2, method: str = DEFAULT_METHOD,
              config_path: Path | None = None, repeats: int = 3, cold: bool = True) -> dict[str, Any]:
    if repeats < 1:
        raise InputError("--repeats: must be at least 1")
    config = bench_config(config_path, method, episodes)
    path = config.path or DEFAULT_CONFIG
    n = len(config.scenarios)
    rss: dict[int, float] = {}
    with tempfile.TemporaryDirectory(prefix="vpi-sumo-bench-") as tmp:
        out_dir = Path(tmp)
        from vpi_sumo.experiments.sweep import EPISODE_FOLDERS, make_folders  # noqa: PLC0415

        make_folders(out_dir, EPISODE_FOLDERS)
        t_spawn = time.perf_counter()
        with EpisodePool(config, workers) as pool:
            pool.map(_chunk, [("alone", [i % n], None) for i in range(workers)])  # start, import, first load
            spawn_s = time.perf_counter() - t_spawn
            for phase in ("alone", "no_vision", "full"):  # one untimed pass of each: per-process caches warm
                _phase(pool, n, phase, out_dir)
            walls: dict[str, list[float]] = {"alone": [], "no_vision": [], "full": []}
            last: dict[str, list[dict]] = {}
            for _ in range(repeats):
                for phase in walls:
                    wall, results = _phase(pool, n, phase, out_dir)
                    walls[phase].append(wall)
                    last[phase] = results
                    for r in results:
                        rss[r["pid"]] = max(rss.get(r["pid"], 0.0), r["rss_mb"])
            if cold:  # `vpi-sumo run` cold right after an (a) and before another: both see the same machine
                before = walls["alone"][-1]
                if sys.flags.dont_write_bytecode:
                    # as this environment has it: every process compiles the package's modules afresh
                    clear_package_bytecode()
                    wall_uncached, _ = _cold_run(path, method, workers, episodes)
                    after = _phase(pool, n, "alone", out_dir)[0]
                    uncached = (wall_uncached, (before + after) / 2)
                    before = after
                    compile_package()
                wall, cold_rss = _cold_run(path, method, workers, episodes)
                around = [before, _phase(pool, n, "alone", out_dir)[0]]
    med = {k: statistics.median(v) for k, v in walls.items()}
    # each ratio is the median over the repeats of that repeat's own ratio: a slow spell of the machine then
    # moves numerator and denominator together instead of whichever phase it happened to fall on
    ratio = {k: statistics.median(x / a for x, a in zip(walls[k], walls["alone"], strict=True)) for k in walls}
    full = last["full"]
    decisions = sum(r["decisions"] for r in full)
    stages = {k: sum(r["stages"][k] for r in full) for k in full[0]["stages"]}
    figures: dict[str, Any] = {
        "config": str(path), "method": method, "episodes": n, "workers": workers, "repeats": repeats,
        "sumo_alone_s": med["alone"], "loop_no_vision_s": med["no_vision"], "full_pipeline_s": med["full"],
        "walls_s": walls, "ratio_loop_no_vision": ratio["no_vision"], "ratio_full_warm": ratio["full"],
        "decisions": decisions, "worker_start_s": spawn_s, "renders_frames": config.methods[0].vision is not None,
        "stage_ms_per_decision": {k: 1e3 * v / max(decisions, 1) for k, v in stages.items()},
        "stage_s": stages,
        "render_describe_ms_per_frame": 1e3 * (stages["render"] + stages["describe"]) / max(decisions, 1),
        "peak_rss_mb_per_worker": sorted(rss.values()),
        "steps": {k: sum(r["steps"] for r in last[k]) for k in last},
    }
    # per simulated step: a method that brakes makes its episodes longer than SUMO's own driver does
    figures["ratio_per_step"] = {k: ratio[k] * figures["steps"]["alone"] / max(figures["steps"][k], 1)
                                 for k in ("no_vision", "full")}
    if cold:
        figures["vpi_sumo_run_s"] = wall
        figures["vpi_sumo_run_peak_rss_mb"] = cold_rss
        figures["sumo_alone_around_cold_s"] = statistics.mean(around)
        figures["ratio_run_cold"] = wall / figures["sumo_alone_around_cold_s"]
        if sys.flags.dont_write_bytecode:
            figures["vpi_sumo_run_uncached_s"] = uncached[0]
            figures["ratio_run_cold_uncached"] = uncached[0] / uncached[1]
    print(format_bench(figures))
    return figures


def format_bench(f: dict[str, Any]) -> str:
    def verdict(ok: bool) -> str:
        return "met" if ok else "NOT met"

    a = f["sumo_alone_s"]
    lines = [
        f"vpi-sumo bench: {f['config']} - {f['episodes']} scenarios, method {f['method']}, {f['workers']} workers,"
        f" median of {f['repeats']} alternating warm runs (ratios: median of each run's own)",
        f"  (a) SUMO alone (no perception, no controller): {a:7.2f} s   1.00x   {f['steps']['alone']} steps",
        f"  (b) closed loop without vision:                {f['loop_no_vision_s']:7.2f} s   "
        f"{f['ratio_loop_no_vision']:.2f}x   {f['steps']['no_vision']} steps "
        f"({f['ratio_per_step']['no_vision']:.2f}x per step)",
        f"  (c) full pipeline, files written (warm):       {f['full_pipeline_s']:7.2f} s   "
        f"{f['ratio_full_warm']:.2f}x   {f['steps']['full']} steps ({f['ratio_per_step']['full']:.2f}x per step), "
        f"{f['decisions']} decisions",
    ]
    if "vpi_sumo_run_s" in f:
        lines.append(f"  (d) `vpi-sumo run` cold, start-up included:    {f['vpi_sumo_run_s']:7.2f} s   "
                     f"{f['ratio_run_cold']:.2f}x   (against (a) just before and after it: "
                     f"{f['sumo_alone_around_cold_s']:.2f} s; peak RSS of its largest process "
                     f"{f['vpi_sumo_run_peak_rss_mb']:.0f} MB)")
        if "vpi_sumo_run_uncached_s" in f:
            uncached = f["vpi_sumo_run_uncached_s"]
            lines.append(f"      the same, compiling the package in every process: {uncached:7.2f} s   "
                         f"{f['ratio_run_cold_uncached']:.2f}x   (this environment sets PYTHONDONTWRITEBYTECODE; "
                         "(d) ran with the cache written once, as any run after a user's first has it)")
    lines.append(f"  worker start-up (spawn, imports, first SUMO load), paid once per sweep: "
                 f"{f['worker_start_s']:.2f} s")
    lines.append("  per decision (ms, summed over the full pipeline's episodes / decisions):")
    per = f["stage_ms_per_decision"]
    lines.append("    " + "  ".join(f"{k} {v:.1f}" for k, v in per.items()))
    frames = f["renders_frames"]  # a method without a describer renders nothing
    per_frame = f"{f['render_describe_ms_per_frame']:.1f} ms" if frames else "- (this method renders no frame)"
    lines.append(f"  render + describe per 1280x720 frame: {per_frame}")
    lines.append("  peak RSS per worker: " + ", ".join(f"{r:.0f} MB" for r in f["peak_rss_mb_per_worker"]))
    lines.append(f"  targets: loop without vision <= {TARGET_LOOP_RATIO}x -> "
                 f"{verdict(f['ratio_loop_no_vision'] <= TARGET_LOOP_RATIO)}"
                 + (f"; render + describe <= {TARGET_FRAME_MS:.0f} ms -> "
                    f"{verdict(f['render_describe_ms_per_frame'] <= TARGET_FRAME_MS)}" if frames else "")
                 + (f"; vpi-sumo run <= {TARGET_PIPELINE_RATIO:.0f}x SUMO alone -> "
                    f"{verdict(f['ratio_run_cold'] <= TARGET_PIPELINE_RATIO)}" if "ratio_run_cold" in f else ""))
    return "\n".join(lines)
