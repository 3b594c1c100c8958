"""Sub-commands of the experiments layer, the top of the house: every command that runs episodes.

``run``, ``merge``, ``scenarios``, ``sumocfg``, ``watch``, ``render``, ``bench``, ``bench-reproduction``,
``train``, ``bench-baselines`` and ``reproduce``. Each parses its arguments here and calls one job module (sweep,
export, training, bench, floor, reproduce); heavy modules are imported when their command runs, so
``vpi-sumo --help`` stays fast.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from vpi_sumo.errors import InputError
from vpi_sumo.files import check_out_dir, check_out_file


def default_workers() -> int:
    """The CPU cores this process may use: one simulation process each (libsumo: one simulation per process)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def add_workers(p: argparse.ArgumentParser, what: str = "simulation processes") -> None:
    """The one ``--workers`` option of every command that runs episodes."""
    p.add_argument("--workers", type=_workers, default=default_workers(),
                   help=f"{what} (libsumo runs one simulation per process; default: the CPU cores, "
                        f"{default_workers()} here)")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("run", help="run every scenario x method of an experiment config")
    p.add_argument("config", type=Path, help="experiment config (TOML)")
    p.add_argument("--out", type=Path, required=True, help="results folder")
    add_workers(p)
    p.add_argument("--overwrite", action="store_true", help="replace results already in --out")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in --out: skip the episodes it recorded (same config only)")
    p.add_argument("--shard", metavar="K/N",
                   help="run only the K-th (1-based) of N slices of the scenarios (then: vpi-sumo merge)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local: this machine's worker pool (default); dask: a Dask cluster (docs/cluster.md)")
    p.add_argument("--address", metavar="URL",
                   help="with --executor dask: the scheduler (tcp://host:port); without it, a LocalCluster of "
                        "--workers single-threaded processes")
    p.add_argument("--methods", help="comma-separated subset of the config's methods")
    p.add_argument("--limit", type=int, help="only the first N scenarios")
    p.add_argument("--report", action="store_true", help="also write tables and figures (vpi-sumo report)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = subparsers.add_parser("merge", help="join the results folders of a sharded run (--shard K/N) into one",
                              description="Check that the shard folders come from the same config and together "
                                          "hold every episode exactly once, then write OUT as one unsharded run "
                                          "would: episodes.csv, decisions.jsonl, per-episode files, manifest, "
                                          "tables and figures.")
    p.add_argument("out", type=Path, metavar="OUT", help="the merged results folder")
    p.add_argument("shards", type=Path, nargs="+", metavar="SHARD_DIR", help="the shards' results folders")
    p.add_argument("--overwrite", action="store_true", help="replace results already in OUT")
    p.add_argument("--move", action="store_true", help="move the per-episode files instead of copying them")
    p.set_defaults(func=cmd_merge)

    p = subparsers.add_parser("scenarios", help="write a config's (generated) scenarios to an explicit list")
    p.add_argument("config", type=Path)
    p.add_argument("--out", type=Path, required=True, help="JSON file")
    p.set_defaults(func=cmd_scenarios)

    p = subparsers.add_parser("sumocfg", help="write a .sumocfg (+ routes) to watch a scenario in sumo-gui")
    p.add_argument("config", type=Path)
    p.add_argument("--scenario", required=True, help="scenario id")
    p.add_argument("--method", help="method (default: the config's first)")
    p.add_argument("--out", type=Path, required=True, help="folder")
    p.set_defaults(func=cmd_sumocfg)

    p = subparsers.add_parser("watch", help="run one closed-loop episode live in sumo-gui (needs a display)")
    p.add_argument("config", type=Path)
    p.add_argument("--scenario", required=True, help="scenario id")
    p.add_argument("--method", help="method (default: the config's first)")
    p.add_argument("--binary", default="sumo-gui", help="SUMO binary driven over TraCI (default sumo-gui)")
    p.set_defaults(func=cmd_watch)

    p = subparsers.add_parser("render", help="render one frame of a scenario at a given time")
    p.add_argument("scenario", type=Path,
                   help="an experiment config (TOML with [scenarios]) or a scenario file (JSON / TOML list)")
    p.add_argument("--at", type=float, required=True, help="simulation time in seconds")
    p.add_argument("--out", type=Path, required=True, help="PNG file")
    p.add_argument("--id", help="scenario id (default: the first)")
    p.add_argument("--method", help="method driving the ego until then (default: the config's first, or oracle)")
    p.add_argument("--view", choices=("front", "topdown", "both"), default="front",
                   help="both: front into --out and top-down beside it (<name>_topdown.png)")
    p.set_defaults(func=cmd_render)

    p = subparsers.add_parser(
        "bench", help="speed: a config's sweep against SUMO alone, with a per-stage breakdown",
        description="Run a config's scenarios (default: paper Dataset 3 with few_shot, the config's outputs) as "
                    "(a) SUMO alone, (b) the closed loop without vision, (c) the full pipeline, warm and "
                    "alternated; then `vpi-sumo run` cold. Prints ratios to (a), milliseconds per decision by "
                    "stage and peak RSS per worker (experiments/bench.py).")
    p.add_argument("--config", type=Path, help="experiment config (default: experiments/paper/dataset3.toml)")
    p.add_argument("--method", default="few_shot", help="one of the config's methods (default: few_shot)")
    p.add_argument("--episodes", type=int, help="only the first N scenarios (default: all)")
    add_workers(p)
    p.add_argument("--repeats", type=int, default=3, help="alternating warm runs of each phase (median)")
    p.add_argument("--no-cold", action="store_true", help="skip the cold `vpi-sumo run`")
    p.add_argument("--json", type=Path, help="also write the figures as JSON")
    p.set_defaults(func=cmd_bench)

    p = subparsers.add_parser(
        "bench-reproduction", help="the reproduction's floor: SUMO alone over every episode it runs",
        description="Run every scenario of the paper configs with SUMO alone and weight it by the episodes "
                    "`vpi-sumo reproduce` runs of it: the least time each stage can take on --workers cores "
                    "(experiments/floor.py). --against DIR sets a finished reproduction's stage times beside it.")
    p.add_argument("--against", type=Path, metavar="DIR",
                   help="the --out folder of a finished `vpi-sumo reproduce`")
    p.add_argument("--quick", action="store_true", help="the --quick reproduction's scenarios")
    p.add_argument("--repeats", type=int, default=3, help="runs of each scenario; the least counts (default 3)")
    add_workers(p)
    p.add_argument("--json", type=Path, help="also write the figures as JSON")
    p.set_defaults(func=cmd_bench_reproduction)

    p = subparsers.add_parser("audit", help="what trivial predictors reach on a scenario set (a fair-world check)",
                              description="Run every scenario with the oracle (paper and safe presets) and report "
                                          "the ceilings of trivial predictors at the trigger and the oracle's "
                                          "conflicts (evaluation/audit.py).")
    p.add_argument("config", type=Path, help="experiment config (TOML)")
    p.add_argument("--out", type=Path, help="also write OUT/audit.csv")
    add_workers(p)
    p.set_defaults(func=cmd_audit)

    p = subparsers.add_parser("bench-safety", help="closed-loop safety cases: who collides (control: no_brake)")
    p.add_argument("--config", type=Path, help="cases config (default: experiments/safety/closed_loop_cases.toml)")
    p.add_argument("--out", type=Path, help="keep the results folder here (default: a temporary folder)")
    add_workers(p)
    p.set_defaults(func=cmd_bench_safety)

    p = subparsers.add_parser(
        "ncap", help="the Euro NCAP-style car-to-pedestrian suite: run it and write the protocol-style table",
        description="Run experiments/ncap/ncap.toml (or --config) into --out and write ncap_results.csv, "
                    "ncap_summary.csv, ncap.md and ncap_junit.xml there (docs/ncap.md). --report-only rewrites "
                    "them from an earlier run's episodes.csv.")
    p.add_argument("--out", type=Path, required=True, help="results folder")
    p.add_argument("--config", type=Path, help="cases config (default: experiments/ncap/ncap.toml)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing results folder")
    p.add_argument("--report-only", action="store_true", help="only rewrite the tables from OUT/episodes.csv")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_workers(p)
    p.set_defaults(func=cmd_ncap)

    p = subparsers.add_parser(
        "train", help="train the SVM / BiLSTM / CAPformer baselines on Dataset 1 and save them",
        description="Collect the Dataset 1 trajectory buffers of CONFIG, split them 70/30 stratified by age "
                    "group and intent, train each model, score it on the test part and by 5-fold "
                    "cross-validation, and save the models under OUT/models/ with metrics.json.")
    p.add_argument("config", metavar="CONFIG", help="experiment config (TOML) describing Dataset 1")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (models go to DIR/models/)")
    _baseline_arguments(p)
    p.add_argument("--cv-folds", type=int, default=None,
                   help="cross-validation folds (0 = skip; default: [train] cv_folds of CONFIG, else 5)")
    p.set_defaults(func=cmd_train)

    p = subparsers.add_parser(
        "bench-baselines", help="time training (78 scenarios) and inference per decision of the baselines",
        description="Without --config, uses 112 synthetic buffers of realistic length (no SUMO); with "
                    "--config, the Dataset 1 buffers of that experiment config.")
    p.add_argument("--config", metavar="CONFIG", help="experiment config whose Dataset 1 buffers to use")
    _baseline_arguments(p)
    p.add_argument("--repeats", type=int, default=5, help="inference calls timed per test buffer (default 5)")
    p.add_argument("--json", metavar="FILE", help="also write the figures to FILE as JSON")
    p.set_defaults(func=cmd_bench_baselines)

    _register_reproduce(subparsers)


def _baseline_arguments(p: argparse.ArgumentParser) -> None:
    from vpi_sumo.baselines.models import MODEL_NAMES  # noqa: PLC0415

    p.add_argument("--models", default=None,
                   help=f"comma-separated models to train (default: [train] models of CONFIG, else "
                        f"{','.join(MODEL_NAMES)})")
    p.add_argument("--model-config", metavar="TOML",
                   help="per-model config overrides: tables [svm], [lstm], [capformer] (over CONFIG's "
                        "[baselines.*] tables)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the split and the folds (default: the config's seed, else 0)")
    add_workers(p, "simulation processes for collecting buffers")


def _register_reproduce(subparsers: argparse._SubParsersAction) -> None:
    from vpi_sumo.experiments.reproduce import PAPER_CONFIGS, QUICK_COUNTS, SUPERVISED  # noqa: PLC0415

    p = subparsers.add_parser(
        "reproduce", help="run the paper's three datasets on the offline backend and compare with the paper",
        description="Train the supervised baselines on Dataset 1's train split, run Datasets 1-3 (and the "
                    "no-pedestrian baseline) from experiments/paper/, write each one's tables and figures and "
                    "DIR/paper_comparison.md + .csv. Everything runs offline (built-in describer and reasoner).")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="results folder")
    add_workers(p)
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
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted reproduction in DIR: finished stages run nothing, an interrupted "
                        "sweep runs only its missing episodes, trained baselines in DIR/models are reused")
    p.add_argument("--compare-only", action="store_true",
                   help="run nothing: rewrite DIR/paper_comparison.md + .csv from the results folders in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_reproduce)


# ------------------------------------------------------------------------------------------------ commands


def _select(config, methods: str | None, limit: int | None):  # noqa: ANN001, ANN202
    if methods:
        names = [m.strip() for m in methods.split(",") if m.strip()]
        known = {m.name for m in config.methods}
        for n in names:
            if n not in known:
                raise InputError(f"--methods: '{n}' is not a method of this config (known: {', '.join(known)})")
        config.methods = [m for m in config.methods if m.name in names]
    if limit is not None:
        if limit < 1:
            raise InputError("--limit: must be >= 1")
        config.scenarios = config.scenarios[:limit]
    return config


def cmd_run(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.config import load_config  # noqa: PLC0415
    from vpi_sumo.experiments.sweep import Shard, SweepStopped, run_sweep  # noqa: PLC0415
    from vpi_sumo.reasoning.log import fallback_line  # noqa: PLC0415

    check_out_dir(args.out)
    shard = Shard.parse(args.shard) if args.shard is not None else None
    config = _select(load_config(args.config), args.methods, args.limit)
    try:
        summary = run_sweep(config, args.out, workers=args.workers, overwrite=args.overwrite, resume=args.resume,
                            shard=shard, executor=args.executor, address=args.address,
                            progress=not args.quiet, argv=sys.argv)
    except SweepStopped as exc:
        print(f"vpi-sumo: stopped: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"vpi-sumo: interrupted; the episodes finished so far are kept in {args.out}: continue with "
              "--resume", file=sys.stderr)
        return 130
    resumed = f", {summary.resumed} of them recorded earlier" if summary.resumed else ""
    print(f"{summary.episodes} episodes ({summary.errors} failed{resumed}) in {summary.wall_s:.1f} s -> "
          f"{summary.out_dir / 'episodes.csv'}")
    if summary.fallbacks.get("decisions"):
        print(fallback_line(summary.fallbacks))
    if args.report:
        from vpi_sumo.evaluation.report import write_report  # noqa: PLC0415

        write_report(args.out, scope=config.metrics["ttc_scope"])
        print(f"tables and figures -> {args.out / 'tables'}, {args.out / 'figures'}")
    return 0


def cmd_merge(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.merge import merge_shards  # noqa: PLC0415

    check_out_dir(args.out, "OUT")
    summary = merge_shards(args.out, args.shards, overwrite=args.overwrite, move=args.move, argv=sys.argv)
    print(f"{summary.episodes} episodes ({summary.errors} failed) from {summary.shards} shards -> "
          f"{summary.out_dir / 'episodes.csv'}; tables and figures -> {summary.out_dir / 'tables'}, "
          f"{summary.out_dir / 'figures'}")
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.config import load_config  # noqa: PLC0415
    from vpi_sumo.simulation.scenario import save_scenarios  # noqa: PLC0415

    check_out_file(args.out)
    config = load_config(args.config)
    save_scenarios(config.scenarios, args.out)
    print(f"{len(config.scenarios)} scenarios -> {args.out}")
    return 0


def cmd_sumocfg(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.config import load_config  # noqa: PLC0415
    from vpi_sumo.experiments.export import export_sumocfg  # noqa: PLC0415

    check_out_dir(args.out)
    config = load_config(args.config)
    path = export_sumocfg(config, args.scenario, args.method, args.out)
    print(f"wrote {path}\nwatch it:  sumo-gui -c {path}")
    return 0


def cmd_watch(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.config import load_config  # noqa: PLC0415
    from vpi_sumo.experiments.export import watch  # noqa: PLC0415

    row = watch(load_config(args.config), args.scenario, args.method, binary=args.binary)
    print({k: row[k] for k in ("scenario_id", "method", "pred_intent", "min_ttc_s", "collision") if k in row})
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    import cv2  # noqa: PLC0415

    from vpi_sumo.experiments.config import load_for_render  # noqa: PLC0415
    from vpi_sumo.experiments.episode import EpisodeRunner  # noqa: PLC0415

    if args.at < 0:
        raise InputError("--at: must be >= 0 s")
    if args.out.suffix.lower() != ".png":
        raise InputError(f"--out: {args.out} must be a .png file")
    check_out_file(args.out)
    config = load_for_render(args.scenario, args.method)
    scenario = config.scenarios[0]
    if args.id is not None:
        matches = [s for s in config.scenarios if s.id == args.id]
        if not matches:
            raise InputError(f"--id: no scenario '{args.id}' in {args.scenario}")
        scenario = matches[0]
    method = args.method or config.methods[0].name
    if method not in {m.name for m in config.methods}:
        raise InputError(f"--method: '{method}' is not a method of {args.scenario}")
    config.output["frames"] = False
    runner = EpisodeRunner(config)
    try:
        out = runner.run(scenario, method, stop_at=args.at)
        snap = out.snapshot
        if snap is None:
            ended = out.n_steps * config.step_length
            raise InputError(f"--at: the episode ended before {args.at} s (at {ended:.2f} s)")
        views = {"front": ["front"], "topdown": ["topdown"], "both": ["front", "topdown"]}[args.view]
        images = {view: runner.render(snap, view) for view in views}
    finally:
        runner.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for view, image in images.items():
        target = args.out if view == views[0] else args.out.with_name(f"{args.out.stem}_topdown.png")
        cv2.imwrite(str(target), image)
        written.append(target)
    print(f"{scenario.id} at t = {snap.t:.2f} s ({method}) -> {', '.join(str(w) for w in written)}")
    return 0


def _figures_to_json(path: Path | None, figures: dict[str, Any]) -> None:
    """A benchmark's ``--json`` file (its path checked with ``check_out_file`` before the benchmark ran)."""
    if path is not None:
        import json  # noqa: PLC0415

        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(figures, indent=2) + "\n")


def cmd_bench(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.bench import run_bench  # noqa: PLC0415

    if args.json:
        check_out_file(args.json, "--json")
    _figures_to_json(args.json, run_bench(episodes=args.episodes, workers=args.workers, method=args.method,
                                          config_path=args.config, repeats=args.repeats, cold=not args.no_cold))
    return 0


def cmd_bench_reproduction(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.floor import run_reproduction_floor  # noqa: PLC0415

    if args.json:
        check_out_file(args.json, "--json")
    _figures_to_json(args.json, run_reproduction_floor(workers=args.workers, against=args.against,
                                                       quick=args.quick, repeats=args.repeats))
    return 0


def cmd_audit(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.audit import format_table, run_audit, verdicts  # noqa: PLC0415
    from vpi_sumo.experiments.config import load_config  # noqa: PLC0415

    if args.out is not None:
        check_out_dir(args.out)
    config = load_config(args.config)
    table = run_audit(config, workers=args.workers)
    print(format_table(table))
    for line in verdicts(table):
        print(line)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        table.round(4).to_csv(args.out / "audit.csv", index=False)
        print(f"audit -> {args.out / 'audit.csv'}")
    return 0


def cmd_bench_safety(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.safety import run_safety_bench  # noqa: PLC0415

    if args.out is not None:
        check_out_dir(args.out)
    totals = run_safety_bench(args.config, workers=args.workers, out=args.out)
    return 0 if all(t["errors"] == 0 for t in totals.values()) else 1


def cmd_ncap(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.ncap import run_ncap  # noqa: PLC0415

    if not args.report_only:
        check_out_dir(args.out)
    result = run_ncap(args.out, config_path=args.config, workers=args.workers, overwrite=args.overwrite,
                      report_only=args.report_only, progress=not args.quiet)
    print(f"{'case':<12}{'method':<18}{'passed':>8}  {'avoided up to km/h':>18}  {'mean impact km/h':>16}")
    for r in result["summary"].itertuples():
        up_to = "control" if r.method == "no_brake" else f"{r.avoided_up_to_kmh:g}"
        print(f"{r.case:<12}{r.method:<18}{r.passed:>4}/{r.tests:<3}  {up_to:>18}  "
              f"{r.mean_impact_speed_kmh:>16.1f}")
    ok, n = result["control"]
    print(f"control (no_brake) made contact in {ok} of {n} tests; tables -> {result['paths']['markdown']}, "
          f"{result['paths']['junit']}")
    return 0 if ok == n else 1


def cmd_train(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.training import cmd_train as train  # noqa: PLC0415

    return train(args)


def cmd_bench_baselines(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.training import cmd_bench  # noqa: PLC0415

    return cmd_bench(args)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.reproduce import Plan, recompare, run_reproduction, summary_table  # noqa: PLC0415

    if args.compare_only:
        md, csv = recompare(args.out)
        print(f"comparison -> {md}, {csv}")
        return 0
    datasets = [d.strip() for d in args.datasets.split(",") if d.strip()] if args.datasets else None
    baselines = [b.strip() for b in args.baselines.split(",") if b.strip()] if args.baselines else None
    plan = Plan.make(args.out, quick=args.quick, datasets=datasets, configs_dir=args.configs,
                     baselines=baselines, cv_folds=args.cv_folds, reuse_models=args.reuse_models)
    rep = run_reproduction(plan, workers=args.workers, overwrite=args.overwrite, resume=args.resume,
                           progress=not args.quiet)
    print()
    print(summary_table(rep))
    if rep.comparison_md:
        print(f"comparison -> {rep.comparison_md}, {rep.comparison_csv}")
    return 0 if all(s.status != "failed" for s in rep.stages) else 1
