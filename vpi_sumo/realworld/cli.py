"""Sub-commands ``vpi-sumo realworld jaad`` (the benchmark) and ``vpi-sumo realworld jaad-cues`` (the cue
table for the simulated world)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from vpi_sumo.errors import InputError
from vpi_sumo.files import check_out_dir, check_out_file
from vpi_sumo.realworld import jaad
from vpi_sumo.realworld.adapters import HISTORIES
from vpi_sumo.realworld.methods import DEFAULT_MAX_TRAIN, JAAD_METHODS, METHODS, REASONER_METHODS
from vpi_sumo.realworld.protocol import BENCHMARK_STRIDE, EVENT_RULES, ProtocolConfig, build_samples, count_by

SPLITS = ("dev", "test")


def register(subparsers: argparse._SubParsersAction) -> None:
    top = subparsers.add_parser("realworld", help="real-world benchmarks on human-annotated data (JAAD)")
    sub = top.add_subparsers(dest="realworld_command", metavar="BENCHMARK")
    top.set_defaults(func=lambda _a: (top.print_help(), 2)[1])

    p = sub.add_parser(
        "jaad", help="the project's reasoners on JAAD by the WACV 2021 crossing-prediction protocol",
        description="Run the reasoners (unchanged, through the box-track and annotation adapters) and reference "
                    "predictors on JAAD observation windows; write OUT/samples.csv, OUT/summary.csv, "
                    "OUT/run.json. "
                    "By default only the development split is used (split_ids/all_videos/train.txt + val.txt). "
                    "The all_videos TEST list is the held-out real-world test set: it is refused unless you pass "
                    "--split test --allow-test.")
    p.add_argument("--data", type=Path, required=True,
                   help="a folder holding annotations/, annotations_attributes/, ... (a JAAD checkout, or the "
                        "unpacked development archive's JAAD-dev/)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--methods", default=",".join(METHODS), help=f"comma list (default all: {', '.join(METHODS)})")
    p.add_argument("--subset", choices=("beh", "all", "both"), default="both",
                   help="JAAD_beh (behaviour pedestrians), JAAD_all (plus bystanders), or both (default)")
    p.add_argument("--split", choices=SPLITS, default="dev",
                   help="dev = all_videos train + val (default); test = all_videos test, needs --allow-test")
    p.add_argument("--allow-test", action="store_true",
                   help="explicitly allow the held-out test videos (only for the final, pre-registered "
                        "measurement)")
    p.add_argument("--backend", choices=("builtin", "openai"), default="builtin",
                   help="reasoner backend (default builtin); openai uses [servers.reasoning] of --config")
    p.add_argument("--config", type=Path, default=None,
                   help="experiment TOML: [servers.reasoning] and [methods.<method>.options] are used")
    p.add_argument("--history", choices=HISTORIES, default="window",
                   help="kinematic log handed to the reasoners: the 16-frame observation (default, the "
                        "benchmark's) or the whole track up to the window's end")
    p.add_argument("--windows", choices=("all", "one"), default="all",
                   help="all = the benchmark's overlapping windows (default); one = one seeded window per "
                        "pedestrian")
    p.add_argument("--stride", type=int, default=BENCHMARK_STRIDE,
                   help=f"frames between windows (default {BENCHMARK_STRIDE} = the benchmark's 0.8 overlap)")
    p.add_argument("--event-rule", choices=EVENT_RULES, default="paper",
                   help="paper (default), benchmark (the benchmark code exactly) or strict (crossers need a "
                        "crossing_point); see docs/realworld.md")
    p.add_argument("--describer-cues", choices=("auto", "full", "shared"), default="auto",
                   help="tags the annotation describer writes: auto (default) = all of a track's tags on "
                        "JAAD_beh, "
                        "only the tags every track has on JAAD_all (bystanders have no behaviour tags)")
    p.add_argument("--irrelevant", choices=("negative", "exclude"), default="negative",
                   help="JAAD crossing=-1 pedestrians: not crossing (default, as the benchmark) or left out")
    p.add_argument("--seed", type=int, default=0, help="seed of the window draw and the folds (default 0)")
    p.add_argument("--cv-folds", type=int, default=5, help="folds of the reference predictors (default 5)")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="processes for reading the XML and for the baselines' fits and inference "
                        "(default min(2, cores))")
    p.add_argument("--sim-models", type=Path, default=None,
                   help="the models/ folder written by 'vpi-sumo train experiments/paper/dataset1.toml --out X' "
                        "(the svm_sim, lstm_sim, capformer_sim rows; without it they are skipped with a note)")
    p.add_argument("--model-config", type=Path, default=None,
                   help="TOML with [svm], [lstm], [capformer] tables overriding the JAAD-trained models' "
                        "configs (default: the paper's sizes)")
    p.add_argument("--baseline-train-windows", type=int, default=DEFAULT_MAX_TRAIN,
                   help="training windows per fold of the JAAD-trained BiLSTM and CAPformer: one seeded "
                        "window per pedestrian, at most this many "
                        f"(default {DEFAULT_MAX_TRAIN}; 0 = every window; the SVM always trains on all)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_run_jaad)

    c = sub.add_parser("jaad-cues", help="P(cue | crossing decision, age group) from the JAAD development split",
                       description="Cue statistics of the behaviour pedestrians before their decision (see "
                                   "vpi_sumo/realworld/cues.py), from the development split only.")
    c.add_argument("--data", type=Path, required=True, help="JAAD checkout or the unpacked JAAD-dev/ folder")
    c.add_argument("--out", type=Path, required=True, help="CSV file to write")
    c.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    c.set_defaults(func=_run_cues)

    k = subparsers.add_parser(
        "calibrate", help="refit the built-in evidence reasoner's priors on the JAAD development split",
        description="Fit the built-in reasoner's kinematic term weights, visual weights, stopped-after-moving "
                    "weight and decision threshold by one logistic regression on the JAAD_beh windows of the "
                    "development split (vpi_sumo/realworld/calibrate.py), cross-validate it by video, and "
                    "write a versioned prior file; reasoners load it with the option prior_file. Only the "
                    "development split is read (split_ids/all_videos train + val).")
    k.add_argument("--data", type=Path, required=True, help="JAAD checkout or the unpacked JAAD-dev/ folder")
    k.add_argument("--out", type=Path, required=True, help="prior file to write (JSON)")
    k.add_argument("--name", default=None, help="the prior's name (default: the file's stem)")
    k.add_argument("--cv-folds", type=int, default=5, help="folds of videos for the before/after metrics (5)")
    k.add_argument("--seed", type=int, default=0, help="seed of the folds (default 0)")
    k.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    k.add_argument("--quiet", action="store_true", help="no progress lines")
    k.set_defaults(func=_run_calibrate)


def select_videos(data: Path, split: str, allow_test: bool) -> tuple[str, ...]:
    """The video ids of ``split``; the held-out test list only with ``allow_test``; never a dev list that
    overlaps the test list."""
    jaad.check_root(data)
    held_out = jaad.heldout_video_ids(data)
    if split == "test":
        if not allow_test:
            raise InputError("--split test: split_ids/all_videos/test.txt is the held-out real-world test set; "
                             "pass --allow-test to use it (tune and select on the dev split only)")
        if not held_out:
            raise InputError(f"{data / 'split_ids/all_videos/test.txt'}: not in this checkout")
        return held_out
    dev = jaad.dev_video_ids(data)
    overlap = sorted(set(dev) & set(held_out))
    if overlap:
        raise InputError(f"{data / 'split_ids/all_videos'}: {len(overlap)} video(s) in both train/val and test "
                         f"(e.g. {overlap[0]})")
    return dev


def _say(quiet: bool):
    def say(message: str) -> None:
        if not quiet:
            print(message, file=sys.stderr, flush=True)
    return say


def _run_jaad(args: argparse.Namespace) -> int:
    from vpi_sumo.realworld.evaluate import RunSettings, evaluate, format_table, parse_methods, write_outputs
    from vpi_sumo.reasoning.cli import options_from_config

    check_out_dir(args.out)
    methods = parse_methods(args.methods)
    if args.cv_folds < 2:
        raise InputError("--cv-folds: must be >= 2")
    subsets = ("beh", "all") if args.subset == "both" else (args.subset,)
    protocol = ProtocolConfig(stride=args.stride, per_pedestrian=args.windows, seed=args.seed,
                              event_rule=args.event_rule, irrelevant=args.irrelevant).check()
    options = {m: options_from_config(args.config, m) for m in methods if m in REASONER_METHODS}
    if args.baseline_train_windows < 0:
        raise InputError("--baseline-train-windows: must be >= 0 (0 = every window)")
    model_overrides = {}
    if args.model_config is not None:
        from vpi_sumo.baselines.train import load_model_overrides

        model_overrides = load_model_overrides(str(args.model_config))
    from vpi_sumo.realworld.baselines import check_jaad_configs

    check_jaad_configs([m for m in methods if m in JAAD_METHODS], model_overrides)
    say = _say(args.quiet)
    t0 = time.perf_counter()
    ids = select_videos(args.data, args.split, args.allow_test)
    videos = jaad.load_videos(args.data, ids, workers=args.workers)
    t_load = time.perf_counter() - t0
    say(f"read {len(videos)} videos ({args.split} split) in {t_load:.1f} s")
    samples = build_samples(videos, "all" if "all" in subsets else "beh", protocol)
    if not samples:
        raise InputError(f"{args.data}: no pedestrian has a full observation window under this protocol")
    settings = RunSettings(methods=methods, subsets=subsets, history=args.history, protocol=protocol,
                           backend=args.backend, options=options, cv_folds=args.cv_folds, seed=args.seed,
                           describer_cues=args.describer_cues,
                           sim_models=str(args.sim_models) if args.sim_models is not None else None,
                           model_overrides=model_overrides, baseline_max_train=args.baseline_train_windows,
                           workers=args.workers)
    result = evaluate(samples, settings, progress=say)
    extra = {"data": str(args.data), "split": args.split, "videos": len(videos), "load_s": round(t_load, 2),
             "wall_s": round(time.perf_counter() - t0, 2)}
    paths = write_outputs(result, args.out, extra)
    print(f"realworld jaad: {args.split} split, {len(videos)} videos; history={args.history}, "
          f"windows={args.windows} (stride {args.stride}), event rule {args.event_rule}, backend {args.backend}")
    for sub in subsets:
        c = count_by(samples, sub)
        print(f"  JAAD_{sub}: {c['windows']} windows of {c['pedestrians']} pedestrians in {c['videos']} videos, "
              f"{c['crossing']} crossing windows ({100.0 * c['crossing'] / max(1, c['windows']):.1f} %)")
    print(format_table(result.summary))
    for note in result.info["rules_chosen_per_fold"].get("skipped", []):
        print(f"  skipped {note}")
    print(f"wrote {', '.join(str(p) for p in paths)} in {time.perf_counter() - t0:.1f} s")
    return 0


def _run_cues(args: argparse.Namespace) -> int:
    from vpi_sumo.realworld.cues import cue_table, write_cue_table

    check_out_file(args.out)
    ids = select_videos(args.data, "dev", False)
    videos = jaad.load_videos(args.data, ids, workers=args.workers)
    table = cue_table(videos)
    write_cue_table(table, args.out)
    n_peds = table.loc[table["grouping"] == "pooled", "n_pedestrians"].max()
    print(f"realworld jaad-cues: {len(videos)} dev videos, {n_peds} behaviour pedestrians with a decision; "
          f"wrote {len(table)} rows to {args.out}")
    return 0


def _run_calibrate(args: argparse.Namespace) -> int:
    from vpi_sumo.realworld.calibrate import calibrate_jaad, default_protocol, format_cv
    from vpi_sumo.reasoning.priors import write_prior

    if args.cv_folds < 2:
        raise InputError("--cv-folds: must be >= 2")
    if args.out.suffix != ".json":
        raise InputError(f"--out {args.out}: a prior file ends in .json")
    check_out_file(args.out)
    say = _say(args.quiet)
    t0 = time.perf_counter()
    ids = select_videos(args.data, "dev", False)
    videos = jaad.load_videos(args.data, ids, workers=args.workers)
    samples = build_samples(videos, "all", default_protocol())
    if not samples:
        raise InputError(f"{args.data}: no pedestrian has a full observation window under the default protocol")
    say(f"read {len(videos)} development videos in {time.perf_counter() - t0:.1f} s")
    command = " ".join(["vpi-sumo calibrate", "--data", args.data.name or str(args.data), "--out", str(args.out),
                        *([] if args.name is None else ["--name", args.name]),
                        *([] if args.cv_folds == 5 else ["--cv-folds", str(args.cv_folds)]),
                        *([] if args.seed == 0 else ["--seed", str(args.seed)])])
    record = calibrate_jaad(samples, videos=ids, command=command, k=args.cv_folds, seed=args.seed,
                            name=args.name or args.out.stem, progress=say)
    write_prior(args.out, record)
    print(f"calibrate: {len(videos)} development videos, fitted on {record['source']['fit_windows']} JAAD_beh "
          f"windows; threshold {record['threshold']:+.3f}; not fitted (built-in kept): "
          f"{', '.join(record['not_fitted']) or 'none'}")
    print(f"cross-validated by video ({record['cv']['folds']} folds), the reasoners before / after:")
    print(format_cv(record["cv"]))
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0
