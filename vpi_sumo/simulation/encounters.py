"""What the pedestrian is doing when the paper's decision is taken, and what they do next: the encounter model.

The generator of a fair benchmark must not let the label leak through what is visible at the decision (the
trigger). Each generated pedestrian therefore has a **state at the trigger**, drawn from a distribution that
depends on the intent only as much as real pedestrians' does, and the intent decides only what happens after:

- ``approach`` (walking toward the path): non-yielding ``cross``; yielding ``stop_short``, the same walk with
  the same timing, stopping just short of the ego's corridor;
- ``along`` (walking along the sidewalk): ``cross`` from up the sidewalk, turning onto the crossing;
  ``walk_along``;
- ``curb`` (standing at the near curb): ``dash``, a late starter who runs; ``wait``;
- ``road`` (standing on the road, short of the corridor): ``cross`` from there, a late starter; ``wait`` there.

Real rates (JAAD development split, ``simulation/data/jaad_cue_table.csv``, pooled over ages, at the event
frame): crossers are walking in 139 of 150 cases, non-crossers in 17 of 37; of those walkers with a recorded
motion direction, crossers move across the road (JAAD ``LAT``) in 139 of 139, non-crossers in 9 of 16. The
typical state distribution of each intent follows these rates. An ambiguity stratum is defined by a measurable
quantity: the total-variation distance between the two intents' state distributions,

    p(state | intent, stratum) = (1 - m) * p_typical(state | intent) + m * p_pooled(state),   m = MIXING[stratum]

so ``clear`` (m = 0) is as informative as real pedestrians, ``high`` (m = 1) not at all, ``moderate`` half way
(``state_distance``). Start side, start offsets and walking speed are drawn independently of the intent.

Timing: every pedestrian's decisive act is timed to the ego's arrival at the crossing with one distribution,
``TIMING_GAP_S``: a crosser reaches the corridor, a yielder its stop point, that many seconds before the ego would
arrive at constant speed. These are forced crossings: DiPietro & King ("Pedestrian gap-acceptance", Highway
Research Record 308, 1970) found 3 s the shortest gap pedestrians accept, and Brewer et al. (TRR 1982, 2006)
85th-percentile accepted gaps of 5.3-9.4 s; a pedestrian who goes at a shorter gap expects the car to yield,
which is exactly what the method must recognise, and one who waits at such a gap is the yielding case. The gaps
are drawn so that the act falls after the paper's trigger, which fires some 1.5-2.2 s before the ego arrives at
25-35 km/h.
"""

from __future__ import annotations

import csv
import random
from functools import lru_cache
from pathlib import Path

STATES: tuple[str, ...] = ("approach", "along", "curb", "road")
#: stratum -> m, the weight of the pooled distribution in each intent's state distribution
MIXING: dict[str, float] = {"clear": 0.0, "moderate": 0.5, "high": 1.0}
#: the decisive act's lead over the ego's arrival (s), uniform; the same for both intents
TIMING_GAP_S = (0.2, 1.4)
#: late starters (standing at the curb or on the road at the trigger) accept a shorter lead
LATE_GAP_S = (0.1, 0.4)
CUE_TABLE = Path(__file__).resolve().parent / "data" / "jaad_cue_table.csv"


@lru_cache(maxsize=4)
def jaad_rates(path: Path = CUE_TABLE, measure: str = "at_event") -> dict[tuple[str, str, str], tuple[int, int]]:
    """(age group, decision, cue) -> (k, n) of the pooled and project rows of the cue table for ``measure``
    (``at_event``: at the decision frame; ``any``: at least once in the 2 s before it)."""
    out = {}
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            if row["measure"] == measure and row["grouping"] in ("pooled", "project"):
                out[(row["age_group"], row["decision"], row["cue"])] = (int(row["k"]), int(row["n"]))
    return out


def _share(decision: str, cue: str) -> float:
    k, n = jaad_rates()[("all", decision, cue)]
    return k / n


def typical_states(intent: str) -> dict[str, float]:
    """p_typical(state | intent) from the JAAD rates (module docstring). The standing crossers of JAAD are late
    starters; here they stand on the road or at the curb alike, and standing non-crossers likewise."""
    decision = "crossing" if intent == "non_yielding" else "not_crossing"
    walk = _share(decision, "walking")
    approach = walk * _share(decision, "walking_lateral")
    stand = 1.0 - walk
    return {"approach": approach, "along": walk - approach, "curb": stand / 2.0, "road": stand / 2.0}


def state_distribution(intent: str, ambiguity: str) -> dict[str, float]:
    m = MIXING[ambiguity]
    own, ny, y = typical_states(intent), typical_states("non_yielding"), typical_states("yielding")
    return {s: (1 - m) * own[s] + m * 0.5 * (ny[s] + y[s]) for s in STATES}


def state_distance(ambiguity: str) -> float:
    """Total-variation distance between the intents' state distributions in a stratum (the stratum's
    definition: 0 = the state at the trigger says nothing about the intent)."""
    a, b = state_distribution("non_yielding", ambiguity), state_distribution("yielding", ambiguity)
    return 0.5 * sum(abs(a[s] - b[s]) for s in STATES)


def draw_state(intent: str, ambiguity: str, rng: random.Random) -> str:
    dist = state_distribution(intent, ambiguity)
    x, acc = rng.random(), 0.0
    for state in STATES:
        acc += dist[state]
        if x < acc:
            return state
    return STATES[-1]


def script_for(intent: str, state: str) -> str:
    """The behaviour script that shows ``state`` at the trigger and then acts on ``intent``."""
    table = {
        ("non_yielding", "approach"): "cross", ("yielding", "approach"): "stop_short",
        ("non_yielding", "along"): "cross", ("yielding", "along"): "walk_along",
        ("non_yielding", "curb"): "dash", ("yielding", "curb"): "wait",
        ("non_yielding", "road"): "cross", ("yielding", "road"): "wait",
    }
    return table[(intent, state)]
