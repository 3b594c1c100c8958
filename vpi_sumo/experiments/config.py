"""Experiment configs (TOML): one loader that validates everything before any simulation starts.

Every table and key is documented in docs/experiments.md. An unknown key, a wrong type, an out-of-range value
or a missing file is an `InputError` naming the field (``section.key``) or the file.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vpi_sumo.control.aeb import aeb_config
from vpi_sumo.errors import InputError
from vpi_sumo.evaluation.metrics import metrics_config
from vpi_sumo.files import config_relative, option_paths, read_toml
from vpi_sumo.perception.trigger import TRIGGER_RADIUS_M
from vpi_sumo.registry import CONTROLLERS, DESCRIBERS, REASONERS, load_class, merged_config
from vpi_sumo.simulation.generate import GenerateSpec, expand_grid, generate
from vpi_sumo.simulation.network import NETWORK_VARIANTS, load_layout, resolve_network
from vpi_sumo.simulation.scenario import Scenario, check_unique_ids, load_scenario_file, scenario_from_dict

# Built-in method names -> (reasoner, describer or None, controller).
BUILTIN_METHODS: dict[str, dict[str, Any]] = {
    "rule_based": {"reasoner": "rule_based", "vision": "none", "controller": "rule_brake"},
    "oracle": {"reasoner": "oracle", "vision": "none", "controller": "tiered"},
    "vision_only": {"reasoner": "vision_only", "vision": "builtin", "controller": "tiered"},
    "kinematics_only": {"reasoner": "kinematics_only", "vision": "none", "controller": "tiered"},
    "zero_shot": {"reasoner": "zero_shot", "vision": "builtin", "controller": "tiered"},
    "few_shot": {"reasoner": "few_shot", "vision": "builtin", "controller": "tiered"},
    "svm": {"reasoner": "svm", "vision": "none", "controller": "tiered"},
    "lstm": {"reasoner": "lstm", "vision": "none", "controller": "tiered"},
    "capformer": {"reasoner": "capformer", "vision": "none", "controller": "tiered"},
    # the control case: nothing of ours brakes (the rule-based reasoner is asked, its answer is not used)
    "no_brake": {"reasoner": "rule_based", "vision": "none", "controller": "passive"},
}

#: The two named presets (docs/controller.md): the method as published, and the safer closed loop.
#: ``decision``: when the reasoner is asked; ``controller``: the resume reading; ``aeb``: the braking guard.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"decision": "paper", "controller": {"resume": "paper", "release_on_yielding": True},
              "aeb": False},
    "safe": {"decision": "continuous", "controller": {"resume": "guarded", "release_on_yielding": False},
             "aeb": True},
}
DECISION_POLICIES: tuple[str, str] = ("paper", "continuous")
#: continuous policy: seconds between re-decisions while the pedestrian is a candidate
DECISION_INTERVAL_S = 0.5

SECTION_DEFAULTS: dict[str, dict[str, Any]] = {
    "experiment": {"name": "experiment", "seed": 0, "network": "signalised", "step_length": 0.05,
                   "max_duration_s": 45.0, "description": ""},
    "perception": {"trigger_radius_m": TRIGGER_RADIUS_M, "corridor_half_width_m": 1.5, "is_junction": "lane",
                   "max_triggers": 3, "rule_speed": "toward_path", "trigger_zone": "junction",
                   "line_of_sight": True},
    "simulation": {"native_yielding": False, "sumo_options": {}, "pedestrian": True},
    "output": {"trajectories": True, "frames": True, "animation_every": 0, "animation_format": "gif"},
}
TOP_LEVEL = {"experiment", "scenarios", "methods", "perception", "simulation", "metrics", "output", "servers",
             "controller", "train", "baselines"}
METHOD_KEYS = {"reasoner", "vision", "controller", "options", "controller_options", "vision_options", "preset",
               "decision", "decision_interval_s", "aeb"}


@dataclass
class MethodSpec:
    """One method of an experiment: reasoner + optional describer + controller, each with merged config."""

    name: str
    reasoner: str
    vision: str | None
    controller: str
    reasoner_config: dict[str, Any]
    vision_config: dict[str, Any]
    controller_config: dict[str, Any]
    preset: str = "paper"
    decision: str = "paper"  # "paper": once per trigger; "continuous": re-decide while a candidate
    decision_interval_s: float = DECISION_INTERVAL_S
    aeb: dict[str, Any] = field(default_factory=lambda: aeb_config(None, "aeb"))

    @property
    def backend(self) -> str:
        return str(self.reasoner_config.get("backend", "builtin"))


@dataclass
class ExperimentConfig:
    path: Path | None
    name: str
    seed: int
    network: Path
    step_length: float
    max_duration_s: float
    scenarios: list[Scenario]
    methods: list[MethodSpec]
    perception: dict[str, Any]
    simulation: dict[str, Any]
    metrics: dict[str, Any]
    output: dict[str, Any]
    servers: dict[str, Any]
    raw: dict[str, Any] = field(default_factory=dict)  # the resolved config, for the manifest

    @property
    def dataset(self) -> str:
        return self.scenarios[0].dataset if self.scenarios else self.name


def _expect(value: Any, types: type | tuple[type, ...], where: str) -> Any:
    if isinstance(value, bool) and types in (int, float, (int, float)):
        raise InputError(f"{where}: must be a number, got {value!r}")
    if not isinstance(value, types):
        names = " or ".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
        raise InputError(f"{where}: must be {names}, got {value!r}")
    return value


def _section(raw: dict[str, Any], name: str) -> dict[str, Any]:
    given = raw.get(name, {})
    _expect(given, dict, name)
    defaults = SECTION_DEFAULTS[name]
    out = copy.deepcopy(defaults)
    for key, value in given.items():
        if key not in defaults:
            raise InputError(f"{name}.{key}: unknown key (known: {', '.join(sorted(defaults))})")
        want = type(defaults[key])
        if want is float:
            _expect(value, (int, float), f"{name}.{key}")
            value = float(value)
        else:
            _expect(value, want, f"{name}.{key}")
        out[key] = value
    return out


def _positive(section: dict[str, Any], key: str, where: str, *, upper: float | None = None) -> None:
    v = section[key]
    if not v > 0 or (upper is not None and v > upper):
        bound = f"in (0, {upper}]" if upper is not None else "> 0"
        raise InputError(f"{where}.{key}: must be {bound}, got {v!r}")


def _check_finite(value: Any, where: str) -> None:
    """TOML spells NaN and the infinities (``nan``, ``inf``), and no number of an experiment config means
    anything as one: every float anywhere in ``value`` (tables and arrays walked) must be finite."""
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InputError(f"{where}: must be a finite number, got {value!r}")
    elif isinstance(value, dict):
        for key, item in value.items():
            _check_finite(item, f"{where}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _check_finite(item, f"{where}[{i}]")


def load_config(path: Path | str, *, overrides: dict[str, Any] | None = None) -> ExperimentConfig:
    path = Path(path)
    raw = read_toml(path)
    if overrides:
        raw = {**raw, **overrides}
    return config_from_dict(raw, base_dir=path.parent, path=path)


def config_from_dict(raw: dict[str, Any], *, base_dir: Path, path: Path | None = None) -> ExperimentConfig:
    for key in raw:
        if key not in TOP_LEVEL:
            raise InputError(f"{key}: unknown table (known: {', '.join(sorted(TOP_LEVEL))})")
        if key != "servers":  # the model clients check their tables field by field, NaN included
            _check_finite(raw[key], key)
    exp = _section(raw, "experiment")
    _positive(exp, "step_length", "experiment", upper=1.0)
    _positive(exp, "max_duration_s", "experiment", upper=3600.0)
    if exp["seed"] < 0:
        raise InputError("experiment.seed: must be >= 0")
    network = _resolve_path_or_name(exp["network"], base_dir, "experiment.network")
    perception = _section(raw, "perception")
    _positive(perception, "trigger_radius_m", "perception", upper=100.0)
    _positive(perception, "corridor_half_width_m", "perception", upper=10.0)
    if perception["is_junction"] not in ("lane", "polygon"):
        raise InputError("perception.is_junction: must be 'lane' or 'polygon'")
    if perception["rule_speed"] not in ("toward_path", "toward_vehicle"):
        raise InputError("perception.rule_speed: must be 'toward_path' or 'toward_vehicle'")
    if perception["trigger_zone"] not in ("junction", "route"):
        raise InputError("perception.trigger_zone: must be 'junction' (the paper) or 'route' (anywhere)")
    if not isinstance(perception["line_of_sight"], bool):
        raise InputError("perception.line_of_sight: must be true or false")
    if perception["max_triggers"] < 1:
        raise InputError("perception.max_triggers: must be >= 1")
    simulation = _section(raw, "simulation")
    metrics = metrics_config(_expect(raw.get("metrics", {}), dict, "metrics"))
    output = _section(raw, "output")
    if output["animation_every"] < 0:
        raise InputError("output.animation_every: must be >= 0 (0 = no animation)")
    if output["animation_format"] not in ("gif", "mp4"):
        raise InputError("output.animation_format: must be 'gif' or 'mp4'")
    servers = _expect(raw.get("servers", {}), dict, "servers")
    for key, value in servers.items():
        if key not in ("reasoning", "vision"):
            raise InputError(f"servers.{key}: unknown server (known: reasoning, vision)")
        _expect(value, dict, f"servers.{key}")
    scenarios = _scenarios(raw.get("scenarios"), base_dir)
    if perception["trigger_zone"] == "junction":
        mid = next((sc for sc in scenarios if sc.crossing_at_m is not None), None)
        if mid is not None:
            raise InputError(f"scenario {mid.id}: a mid-block encounter (crossing_at_m) never reaches the "
                             "junction trigger zone; set perception.trigger_zone = 'route'")
    methods = _methods(raw.get("methods"), raw.get("controller", {}), servers, base_dir)
    resolved = copy.deepcopy(raw)
    resolved["experiment"] = {**exp, "network": str(network)}
    resolved.update(perception=perception, simulation=simulation, metrics=metrics, output=output)
    return ExperimentConfig(
        path=path, name=exp["name"], seed=exp["seed"], network=network, step_length=exp["step_length"],
        max_duration_s=exp["max_duration_s"], scenarios=scenarios, methods=methods, perception=perception,
        simulation=simulation, metrics=metrics, output=output, servers=servers, raw=resolved,
    )


def _resolve_path_or_name(value: str, base_dir: Path, where: str) -> Path:
    """A variant name, or a .net.xml path relative to the config's folder, read (and so checked) now: an
    empty, malformed or unusable network is an InputError naming it before SUMO ever opens it."""
    if value in NETWORK_VARIANTS:
        try:
            return resolve_network(value)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
    p = Path(config_relative(value, base_dir))
    if not p.is_file():
        raise InputError(f"{where}: network file {p} not found (or give one of: {', '.join(NETWORK_VARIANTS)})")
    try:
        load_layout(p)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    return resolve_network(p)


def _scenarios(section: Any, base_dir: Path) -> list[Scenario]:
    if section is None:
        raise InputError("scenarios: missing (give scenarios.file, scenarios.generate, scenarios.grid or "
                         "[[scenarios.list]])")
    _expect(section, dict, "scenarios")
    for key in section:
        if key not in ("file", "generate", "grid", "list"):
            raise InputError(f"scenarios.{key}: unknown key (known: file, generate, grid, list)")
    out: list[Scenario] = []
    if "file" in section:
        files = section["file"] if isinstance(section["file"], list) else [section["file"]]
        for f in files:
            _expect(f, str, "scenarios.file")
            p = Path(f) if Path(f).is_absolute() else base_dir / f
            out += load_scenario_file(p)
    if "list" in section:
        _expect(section["list"], list, "scenarios.list")
        out += [scenario_from_dict(d, source="scenarios.list", index=i) for i, d in enumerate(section["list"])]
    if "generate" in section:
        gens = section["generate"] if isinstance(section["generate"], list) else [section["generate"]]
        for i, g in enumerate(gens):
            where = "scenarios.generate" if len(gens) == 1 else f"scenarios.generate[{i}]"
            _expect(g, dict, where)
            out += generate(GenerateSpec.from_dict(g, where))
    if "grid" in section:
        grids = section["grid"] if isinstance(section["grid"], list) else [section["grid"]]
        for i, g in enumerate(grids):
            out += expand_grid(g, "scenarios.grid" if len(grids) == 1 else f"scenarios.grid[{i}]")
    if not out:
        raise InputError("scenarios: no scenarios given")
    check_unique_ids(out, "scenarios")
    return out


def _methods(section: Any, controller_defaults: Any, servers: dict[str, Any], base_dir: Path) -> list[MethodSpec]:
    if section is None:
        raise InputError("methods: missing (e.g. [methods] run = [\"rule_based\", \"oracle\"])")
    _expect(section, dict, "methods")
    _expect(controller_defaults, dict, "controller")
    for key, value in controller_defaults.items():
        if key not in CONTROLLERS:
            raise InputError(f"controller.{key}: unknown controller (known: {', '.join(sorted(CONTROLLERS))})")
        _expect(value, dict, f"controller.{key}")
    run = section.get("run")
    if not isinstance(run, list) or not run or not all(isinstance(m, str) for m in run):
        raise InputError("methods.run: must be a non-empty list of method names")
    if len(set(run)) != len(run):
        raise InputError("methods.run: a method is listed twice")
    for key in section:
        if key != "run" and key not in run:
            raise InputError(f"methods.{key}: defined but not listed in methods.run")
    specs = []
    for name in run:
        table = section.get(name, {})
        _expect(table, dict, f"methods.{name}")
        base = BUILTIN_METHODS.get(name, BUILTIN_METHODS.get(str(table.get("reasoner", "")), {}))
        if not table and name not in BUILTIN_METHODS:
            raise InputError(f"methods.run: '{name}' is neither a built-in method "
                             f"({', '.join(BUILTIN_METHODS)}) nor defined in a [methods.{name}] table")
        for key in table:
            if key not in METHOD_KEYS:
                raise InputError(f"methods.{name}.{key}: unknown key (known: {', '.join(sorted(METHOD_KEYS))})")
        reasoner = table.get("reasoner", base.get("reasoner"))
        vision = table.get("vision", base.get("vision", "none"))
        controller = table.get("controller", base.get("controller", "tiered"))
        for key, value, table_ in (("reasoner", reasoner, REASONERS), ("controller", controller, CONTROLLERS)):
            if value not in table_:
                raise InputError(f"methods.{name}.{key}: unknown {key} '{value}' "
                                 f"(known: {', '.join(sorted(table_))})")
        if vision not in DESCRIBERS and vision != "none":
            raise InputError(f"methods.{name}.vision: unknown describer '{vision}' "
                             f"(known: none, {', '.join(sorted(DESCRIBERS))})")
        opts = dict(_expect(table.get("options", {}), dict, f"methods.{name}.options"))
        rcls = load_class(REASONERS, "reasoner", reasoner)
        rdefaults = rcls.default_config()
        if "server" in rdefaults:
            opts["server"] = {**rdefaults["server"], **servers.get("reasoning", {}), **opts.get("server", {})}
        # cache_dir, model_dir, exemplars_dir, prior_file: from the config file's folder, not the current one
        option_paths(opts, base_dir)
        reasoner_config = merged_config(rcls, opts, f"methods.{name}.options")
        vision_config: dict[str, Any] = {}
        if vision != "none":
            vcls = load_class(DESCRIBERS, "describer", vision)
            vopts = dict(_expect(table.get("vision_options", {}), dict, f"methods.{name}.vision_options"))
            if vision != "builtin":
                vopts = {**servers.get("vision", {}), **vopts}
            vision_config = merged_config(vcls, vopts, f"methods.{name}.vision_options")
        preset_name = table.get("preset", "paper")
        if preset_name not in PRESETS:
            raise InputError(f"methods.{name}.preset: must be one of {', '.join(PRESETS)}, got {preset_name!r}")
        preset = PRESETS[preset_name]
        ccls = load_class(CONTROLLERS, "controller", controller)
        known = ccls.default_config()
        copts = {**{k: v for k, v in preset["controller"].items() if k in known},
                 **controller_defaults.get(controller, {}),
                 **_expect(table.get("controller_options", {}), dict, f"methods.{name}.controller_options")}
        controller_config = merged_config(ccls, copts, f"methods.{name}.controller_options")
        ccls(controller_config)  # a pure state machine, built once here so that a bad value fails with the config
        decision = table.get("decision", preset["decision"])
        if decision not in DECISION_POLICIES:
            raise InputError(f"methods.{name}.decision: must be one of {', '.join(DECISION_POLICIES)}, "
                             f"got {decision!r}")
        interval = table.get("decision_interval_s", DECISION_INTERVAL_S)
        if isinstance(interval, bool) or not isinstance(interval, (int, float)) or not 0.05 <= interval <= 60.0:
            raise InputError(f"methods.{name}.decision_interval_s: must be a number in [0.05, 60], "
                             f"got {interval!r}")
        aeb = table.get("aeb", preset["aeb"])
        aeb = aeb_config({"enabled": aeb} if isinstance(aeb, bool) else
                         {"enabled": True, **_expect(aeb, dict, f"methods.{name}.aeb")}, f"methods.{name}.aeb")
        specs.append(MethodSpec(name, reasoner, None if vision == "none" else vision, controller,
                                reasoner_config, vision_config, controller_config, preset_name, decision,
                                float(interval), aeb))
    return specs


def load_for_render(path: Path, method: str | None) -> ExperimentConfig:
    """An ExperimentConfig from either a config or a bare scenario file (then: signalised network, oracle)."""
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    if path.suffix == ".toml" and "[scenarios" in path.read_text():
        return load_config(path)
    raw = {"scenarios": {"file": str(path.resolve())}, "methods": {"run": [method or "oracle"]},
           "output": {"frames": False}}
    return config_from_dict(raw, base_dir=path.parent)
