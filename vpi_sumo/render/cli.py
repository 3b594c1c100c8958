"""`vpi-sumo render`: one front-camera (and/or top-down) frame of a scenario at a given time, no sweep."""

from __future__ import annotations

import argparse
from pathlib import Path

from vpi_sumo.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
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


def load_for_render(path: Path, method: str | None):  # noqa: ANN201
    """An ExperimentConfig from either a config or a bare scenario file (then: signalised network, oracle)."""
    from vpi_sumo.experiments.config import config_from_dict, load_config  # noqa: PLC0415

    if not path.is_file():
        raise InputError(f"{path}: file not found")
    if path.suffix == ".toml" and "[scenarios" in path.read_text():
        return load_config(path)
    raw = {"scenarios": {"file": str(path.resolve())}, "methods": {"run": [method or "oracle"]},
           "output": {"frames": False}}
    return config_from_dict(raw, base_dir=path.parent)


def cmd_render(args: argparse.Namespace) -> int:
    import cv2  # noqa: PLC0415

    from vpi_sumo.experiments.episode import EpisodeRunner, _render_front, _render_topdown  # noqa: PLC0415

    if args.at < 0:
        raise InputError("--at: must be >= 0 s")
    if args.out.suffix.lower() != ".png":
        raise InputError(f"--out: {args.out} must be a .png file")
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
    finally:
        runner.close()
    snap = out.row.get("snapshot")
    if snap is None:
        ended = out.n_steps * config.step_length
        raise InputError(f"--at: the episode ended before {args.at} s (at {ended:.2f} s)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    written = []
    if args.view in ("front", "both"):
        cv2.imwrite(str(args.out), _render_front(config, snap))
        written.append(args.out)
    if args.view in ("topdown", "both"):
        target = args.out if args.view == "topdown" else args.out.with_name(f"{args.out.stem}_topdown.png")
        cv2.imwrite(str(target), _render_topdown(config, snap))
        written.append(target)
    print(f"{scenario.id} at t = {snap.t:.2f} s ({method}) -> {', '.join(str(w) for w in written)}")
    return 0
