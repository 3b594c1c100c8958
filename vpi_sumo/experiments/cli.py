"""Sub-commands of the experiments layer: run, scenarios, sumocfg, bench."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vpi_sumo.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("run", help="run every scenario x method of an experiment config")
    p.add_argument("config", type=Path, help="experiment config (TOML)")
    p.add_argument("--out", type=Path, required=True, help="results folder")
    p.add_argument("--workers", type=int, default=1, help="worker processes (libsumo: one simulation each)")
    p.add_argument("--overwrite", action="store_true", help="replace results already in --out")
    p.add_argument("--methods", help="comma-separated subset of the config's methods")
    p.add_argument("--limit", type=int, help="only the first N scenarios")
    p.add_argument("--report", action="store_true", help="also write tables and figures (vpi-sumo report)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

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

    p = subparsers.add_parser("bench", help="speed benchmark: SUMO alone vs the full closed loop")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--method", default="rule_based")
    p.add_argument("--config", type=Path, help="experiment config (default: a generated Dataset 3-like set)")
    p.set_defaults(func=cmd_bench)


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
    from vpi_sumo.experiments.sweep import run_sweep  # noqa: PLC0415

    config = _select(load_config(args.config), args.methods, args.limit)
    summary = run_sweep(config, args.out, workers=args.workers, overwrite=args.overwrite,
                        progress=not args.quiet, argv=sys.argv)
    print(f"{summary.episodes} episodes ({summary.errors} failed) in {summary.wall_s:.1f} s -> "
          f"{summary.out_dir / 'episodes.csv'}")
    if args.report:
        from vpi_sumo.evaluation.figures import build_figures  # noqa: PLC0415
        from vpi_sumo.evaluation.tables import build_tables  # noqa: PLC0415

        build_tables(args.out)
        build_figures(args.out, scope=config.metrics["ttc_scope"])
        print(f"tables and figures -> {args.out / 'tables'}, {args.out / 'figures'}")
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.config import load_config  # noqa: PLC0415
    from vpi_sumo.simulation.scenario import save_scenarios  # noqa: PLC0415

    config = load_config(args.config)
    save_scenarios(config.scenarios, args.out)
    print(f"{len(config.scenarios)} scenarios -> {args.out}")
    return 0


def cmd_sumocfg(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.config import load_config  # noqa: PLC0415
    from vpi_sumo.experiments.export import export_sumocfg  # noqa: PLC0415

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


def cmd_bench(args: argparse.Namespace) -> int:
    from vpi_sumo.experiments.bench import run_bench  # noqa: PLC0415

    run_bench(episodes=args.episodes, workers=args.workers, method=args.method, config_path=args.config)
    return 0
