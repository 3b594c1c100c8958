"""Generated scenario sets: a count, strata (exact counts or weights), parameter ranges and a seed.

Allocation is exact and reproducible: age groups are allocated first, intents within each age group (so the
paper's Dataset 2, 60 per age with 40 non-yielding each, is exact), and the ambiguity levels over the whole set
(so Dataset 1's 63 / 35 / 14 is exact). Largest-remainder rounding turns weights into counts.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any

from vpi_sumo.errors import InputError
from vpi_sumo.records import AGE_GROUPS, AMBIGUITIES, INTENTS
from vpi_sumo.simulation.encounters import LATE_GAP_S, TIMING_GAP_S, draw_state, script_for
from vpi_sumo.simulation.population import sample_appearance
from vpi_sumo.simulation.scenario import ROUTES, SIDES, Scenario, scenario_from_dict

#: share of pedestrians (either intent) who run rather than walk, and by how much faster (priors)
RUNNING_SHARE = 0.15
RUNNING_FACTOR = 1.6
#: a pedestrian standing on the road waits this far (m) from the ego's path: 0.5-1.3 m outside its corridor
ROAD_STAND_OFFSET_M = (2.0, 2.8)
#: walking distance from the curb to the ego's corridor (inner lane of two, 3.5 m each, corridor half-width
#: 1.5 m): near side 3.5 + 1.75 - 1.5, far side 7 + 1.75 - 1.5 (m); the ego's departure point to the exit
#: crosswalk is at least this far beyond ego_start_m (m); a walk is given this many seconds to spare
CORRIDOR_FROM_CURB_M = {"right": 3.75, "left": 7.25}
EGO_START_TO_CROSSING_M = 10.0
WALK_SLACK_S = 3.0


@dataclass
class GenerateSpec:
    count: int
    seed: int = 0
    dataset: str = "generated"
    id_prefix: str = ""
    age: dict[str, float] = field(default_factory=lambda: {a: 1.0 for a in AGE_GROUPS})
    intent: dict[str, float] = field(default_factory=lambda: {i: 1.0 for i in INTENTS})
    ambiguity: dict[str, float] = field(default_factory=lambda: {"clear": 63, "moderate": 35, "high": 14})
    routes: dict[str, float] = field(default_factory=lambda: {"straight": 1.0})
    ego_speed_kmh: tuple[float, float] = (25.0, 35.0)
    ped_speed_mps: tuple[float, float] | None = None  # None: by age group (population.WALK_SPEED_MPS)
    gap_s: tuple[float, float] | None = None  # None: the encounter model's timing (encounters.TIMING_GAP_S)
    ego_start_m: tuple[float, float] = (55.0, 80.0)
    occluder_prob: float = 0.0
    bystanders: tuple[int, int] = (0, 0)
    background_traffic_prob: float = 0.0

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "scenarios.generate") -> GenerateSpec:
        known = set(cls.__dataclass_fields__)
        for key in data:
            if key not in known:
                raise InputError(f"{where}.{key}: unknown key (known: {', '.join(sorted(known))})")
        if "count" not in data:
            raise InputError(f"{where}.count: missing")
        kw: dict[str, Any] = {}
        for key, value in data.items():
            w = f"{where}.{key}"
            if key in ("count", "seed"):
                if not isinstance(value, int) or isinstance(value, bool) or value < (1 if key == "count" else 0):
                    raise InputError(f"{w}: must be an integer >= {1 if key == 'count' else 0}, got {value!r}")
                if key == "count" and value > 100_000:
                    raise InputError(f"{w}: at most 100000 scenarios")
            elif key in ("dataset", "id_prefix"):
                if not isinstance(value, str):
                    raise InputError(f"{w}: must be a string")
            elif key in ("age", "intent", "ambiguity", "routes"):
                allowed = {"age": AGE_GROUPS, "intent": INTENTS, "ambiguity": AMBIGUITIES, "routes": ROUTES}[key]
                value = _weights(value, allowed, w)
            elif key in ("ego_speed_kmh", "ped_speed_mps", "gap_s", "ego_start_m", "bystanders"):
                value = _range(value, w, integer=key == "bystanders")
            elif key in ("occluder_prob", "background_traffic_prob"):
                # not a number, a bool, or outside [0, 1] (nan too)
                if not isinstance(value, (int, float)) or isinstance(value, bool) or not 0.0 <= value <= 1.0:
                    raise InputError(f"{w}: must be a probability in [0, 1], got {value!r}")
            kw[key] = value
        return cls(**kw)


def _weights(value: Any, allowed: tuple[str, ...], where: str) -> dict[str, float]:
    if not isinstance(value, dict) or not value:
        raise InputError(f"{where}: must be a table of {'/'.join(allowed)} = weight or count")
    for k, v in value.items():
        if k not in allowed:
            raise InputError(f"{where}.{k}: unknown (known: {', '.join(allowed)})")
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
            raise InputError(f"{where}.{k}: must be a finite non-negative number, got {v!r}")
    if sum(value.values()) <= 0:
        raise InputError(f"{where}: weights sum to zero")
    return {k: float(v) for k, v in value.items()}


def _range(value: Any, where: str, integer: bool = False) -> tuple[float, float]:
    ok = isinstance(value, (list, tuple)) and len(value) == 2 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok or value[0] > value[1]:
        raise InputError(f"{where}: must be [min, max] with min <= max, got {value!r}")
    return (int(value[0]), int(value[1])) if integer else (float(value[0]), float(value[1]))


def allocate(total: int, weights: dict[str, float]) -> dict[str, int]:
    """Largest-remainder apportionment of `total` by `weights` (exact counts when weights already sum to it)."""
    s = sum(weights.values())
    raw = {k: total * w / s for k, w in weights.items()}
    counts = {k: int(v) for k, v in raw.items()}
    rest = total - sum(counts.values())
    for k in sorted(raw, key=lambda k: (-(raw[k] - counts[k]), list(weights).index(k)))[:rest]:
        counts[k] += 1
    return counts


def _spread(counts: dict[str, int], rng: random.Random) -> list[str]:
    labels = [k for k, n in counts.items() for _ in range(n)]
    rng.shuffle(labels)
    return labels


def generate(spec: GenerateSpec) -> list[Scenario]:
    rng = random.Random(spec.seed)
    pairs: list[tuple[str, str]] = []
    for age, n_age in allocate(spec.count, spec.age).items():
        for intent, n in allocate(n_age, spec.intent).items():
            pairs += [(age, intent)] * n
    rng.shuffle(pairs)
    ambiguities = _spread(allocate(spec.count, spec.ambiguity), rng)
    routes = _spread(allocate(spec.count, spec.routes), rng)
    prefix = spec.id_prefix or spec.dataset
    scenarios = []
    for i, ((age, intent), ambiguity, route) in enumerate(zip(pairs, ambiguities, routes, strict=True)):
        srng = random.Random(f"{spec.seed}:{i}")
        data = _sample_one(srng, spec, f"{prefix}-{i:04d}", i, age, intent, ambiguity, route)
        scenarios.append(scenario_from_dict(data, source="scenarios.generate", index=i))
    return scenarios


def _sample_one(rng: random.Random, spec: GenerateSpec, sid: str, index: int, age: str, intent: str,
                ambiguity: str, route: str) -> dict[str, Any]:
    """One pedestrian of the encounter model (simulation/encounters.py): everything visible before the trigger
    is drawn independently of the intent, except the state at the trigger, whose distribution depends on the
    intent as JAAD's pedestrians' does, mixed toward the pooled distribution by the ambiguity stratum."""
    look = sample_appearance(age, rng)  # type: ignore[arg-type]
    start_side = rng.choice(SIDES)
    state = draw_state(intent, ambiguity, rng)
    if state == "curb" and start_side == "left":
        # from the far curb no late starter reaches the ego's lane in time; the far side's place to stand and
        # wait is the road short of the ego's lane (the centre line), for either intent
        state = "road"
    behaviour = script_for(intent, state)
    running = rng.random() < RUNNING_SHARE  # both intents: runners who cross and runners who stop
    speed = look.walk_speed_mps * (RUNNING_FACTOR if running else 1.0)
    if spec.ped_speed_mps is not None:
        speed = rng.uniform(*spec.ped_speed_mps)
    start_back = round(rng.uniform(0.3, 2.0), 2)
    start_along = 0.0
    lateral: float | None = None
    params: dict[str, float] = {}
    gap = rng.uniform(*(spec.gap_s or TIMING_GAP_S))
    if state == "along":
        start_along = round(rng.uniform(6.0, 10.0), 2)
        start_back = round(rng.uniform(0.5, 1.5), 2)
    elif state == "curb":
        start_back = round(rng.uniform(0.05, 0.3), 2)
        gap = rng.uniform(*(spec.gap_s or LATE_GAP_S))
        if behaviour == "dash":
            params = {"dash_speed_mps": round(min(6.0, max(2.5, speed * rng.uniform(1.8, 2.4))), 2),
                      "onset_s": round(rng.uniform(0.12, 0.28), 2)}
    elif state == "road":
        lateral = round(ROAD_STAND_OFFSET_M[0] + rng.random() * (ROAD_STAND_OFFSET_M[1] - ROAD_STAND_OFFSET_M[0]),
                        2)
        gap = rng.uniform(*(spec.gap_s or LATE_GAP_S))
    if behaviour in ("wait", "stop_short", "walk_along"):
        params["go_after_pass"] = float(rng.random() < 0.5)
    ego_speed = rng.uniform(*spec.ego_speed_kmh) / 3.6
    ego_start = rng.uniform(*spec.ego_start_m)
    if state in ("approach", "along"):
        # the walk must fit before the ego arrives: ego far enough back, else a shorter lead along the sidewalk
        walk_m = start_back + start_along + CORRIDOR_FROM_CURB_M[start_side]
        need_s = walk_m / speed + WALK_SLACK_S
        ego_start = max(ego_start, min(140.0, ego_speed * need_s - EGO_START_TO_CROSSING_M))
        spare = (ego_start + EGO_START_TO_CROSSING_M) / ego_speed - WALK_SLACK_S
        if walk_m / speed > spare:
            start_along = round(max(0.0, spare * speed - walk_m + start_along), 2)
    occluder = route == "straight" and state != "road" and rng.random() < spec.occluder_prob
    if occluder:
        start_along = round(rng.uniform(2.5, 4.5), 2) if state != "along" else start_along
    return {
        "id": sid,
        "seed": spec.seed * 100_000 + index,
        "dataset": spec.dataset,
        "age_group": age,
        "intent": intent,
        "ambiguity": ambiguity,
        "behaviour": behaviour,
        "behaviour_params": params,
        "ego_speed_kmh": round(ego_speed * 3.6, 2),
        "ego_route": route,
        "ego_start_m": round(ego_start, 1),
        "ped_speed_mps": round(min(speed, 6.0), 2),
        "start_side": start_side,
        "start_back_m": start_back,
        "start_along_m": start_along,
        "lateral_offset_m": lateral,
        "gap_s": round(gap, 2),
        "occluder": occluder,
        "bystanders": rng.randint(*spec.bystanders),
        "background_traffic": rng.random() < spec.background_traffic_prob,
        "height_m": look.height_m,
        "grey_hair": look.grey_hair,
        "stooped": look.stooped,
        "cane": look.cane,
    }


# ---- deterministic grids -----------------------------------------------------------------------------------

GRID_KEYS = ("id_prefix", "seed", "dataset", "cases")


def expand_grid(data: dict[str, Any], where: str = "scenarios.grid") -> list[Scenario]:
    """The Cartesian product of a grid table, in a stable order with stable ids.

    ``cases`` (a table of named scenario tables; optional) is the outer loop; every other key that is a scenario
    field names an axis: a list of values, iterated in the order given, the last axis fastest. A case's own fields
    and the axes together make each scenario; the id is ``<id_prefix><case>-<axis value>-...``, so it does not
    change when the grid is extended by other cases. Seeds are ``seed * 100000 + index``.
    """
    from itertools import product  # noqa: PLC0415

    from vpi_sumo.simulation.scenario import FIELD_NAMES  # noqa: PLC0415

    if not isinstance(data, dict):
        raise InputError(f"{where}: must be a table")
    cases = data.get("cases", {"": {}})
    if not isinstance(cases, dict) or not cases or not all(isinstance(c, dict) for c in cases.values()):
        raise InputError(f"{where}.cases: must be a table of named scenario tables")
    axes: dict[str, list[Any]] = {}
    for key, value in data.items():
        if key in GRID_KEYS:
            continue
        if key not in FIELD_NAMES or key in ("id", "seed", "dataset"):
            raise InputError(f"{where}.{key}: not a grid key ({', '.join(GRID_KEYS)}) or scenario field")
        if not isinstance(value, list) or not value:
            raise InputError(f"{where}.{key}: an axis must be a non-empty list of values")
        axes[key] = value
    prefix = data.get("id_prefix", "")
    seed = data.get("seed", 0)
    dataset = data.get("dataset", "grid")
    if not isinstance(prefix, str) or not isinstance(dataset, str):
        raise InputError(f"{where}: id_prefix and dataset must be strings")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"{where}.seed: must be an integer >= 0, got {seed!r}")
    out = []
    for name, case in cases.items():
        for combo in product(*axes.values()):
            values = dict(zip(axes, combo, strict=True))
            parts = [name] if name else []
            parts += [f"{v:g}" if isinstance(v, float) else str(v) for v in combo]
            index = len(out)
            row = {"dataset": dataset, **case, **values, "id": prefix + "-".join(parts),
                   "seed": seed * 100_000 + index}
            out.append(scenario_from_dict(row, source=where, index=index))
    return out
