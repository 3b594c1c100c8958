"""The fair world's generator (docs/world.md): the encounter model and the population, without SUMO."""

from __future__ import annotations

import random
import statistics
from collections import Counter

import numpy as np
import pytest

from vpi_sumo.errors import InputError
from vpi_sumo.evaluation.audit import tree_accuracy
from vpi_sumo.simulation import encounters, population
from vpi_sumo.simulation.generate import GenerateSpec, generate


def test_strata_are_defined_by_the_distance_between_the_intents_state_distributions() -> None:
    clear, moderate, high = (encounters.state_distance(a) for a in ("clear", "moderate", "high"))
    assert high == pytest.approx(0.0, abs=1e-12)
    assert moderate == pytest.approx(clear / 2)
    # clear is as informative as JAAD's pedestrians: crossers walk in 139 of 150 cases, non-crossers 17 of 37;
    # the distance is at least the walking-rate gap and below 1 (real pedestrians do not give the label away)
    assert 139 / 150 - 17 / 37 <= clear < 1.0
    for intent in ("yielding", "non_yielding"):
        for stratum in ("clear", "moderate", "high"):
            assert sum(encounters.state_distribution(intent, stratum).values()) == pytest.approx(1.0)


def test_typical_states_follow_the_jaad_rates() -> None:
    ny, y = encounters.typical_states("non_yielding"), encounters.typical_states("yielding")
    assert ny["approach"] + ny["along"] == pytest.approx(139 / 150)
    assert ny["approach"] / (ny["approach"] + ny["along"]) == pytest.approx(139 / 139)  # walking across
    assert y["approach"] / (y["approach"] + y["along"]) == pytest.approx(9 / 16)
    assert y["curb"] + y["road"] == pytest.approx(1 - 17 / 37)


def test_every_state_has_a_script_for_both_intents_that_keeps_the_label() -> None:
    from vpi_sumo.simulation.scenario import scenario_from_dict

    for state in encounters.STATES:
        for intent in ("yielding", "non_yielding"):
            behaviour = encounters.script_for(intent, state)
            # the scenario reader derives the label from the script and refuses a contradicting one
            assert scenario_from_dict({"id": "x", "behaviour": behaviour, "intent": intent}).intent == intent
            other = "yielding" if intent == "non_yielding" else "non_yielding"
            with pytest.raises(InputError, match="intent"):
                scenario_from_dict({"id": "x", "behaviour": behaviour, "intent": other})


def _set(count: int = 1200, seed: int = 11, **kw):
    return generate(GenerateSpec(count=count, seed=seed, **kw))


def test_start_side_and_appearance_do_not_depend_on_the_intent() -> None:
    # the same scenario index draws the same pedestrian whatever the intent: appearance and start side come
    # before the only intent-dependent draw (the state at the trigger)
    a = _set(60, intent={"non_yielding": 1}, age={"adult": 1})
    b = _set(60, intent={"yielding": 1}, age={"adult": 1})
    for x, y in zip(a, b, strict=True):
        assert (x.height_m, x.grey_hair, x.stooped, x.cane, x.start_side) == \
            (y.height_m, y.grey_hair, y.stooped, y.cane, y.start_side)
    # and over a mixed set the start side is as likely left for either intent
    scs = _set()
    intents = ("yielding", "non_yielding")
    left = {i: np.mean([s.start_side == "left" for s in scs if s.intent == i]) for i in intents}
    assert abs(left["yielding"] - left["non_yielding"]) < 0.07


def test_in_the_high_stratum_the_state_at_the_trigger_says_nothing() -> None:
    rng = random.Random(3)
    n = 4000
    intents = ("yielding", "non_yielding")
    states = {i: Counter(encounters.draw_state(i, "high", rng) for _ in range(n)) for i in intents}
    for state in encounters.STATES:
        assert abs(states["yielding"][state] - states["non_yielding"][state]) / n < 0.04


def test_walking_speeds_follow_the_cited_studies() -> None:
    rng = random.Random(5)
    for age, (mean, _sd) in population.WALK_SPEED_MPS.items():
        speeds = [population.sample_walk_speed(age, rng) for _ in range(4000)]  # type: ignore[arg-type]
        assert statistics.fmean(speeds) == pytest.approx(mean, abs=0.03)
    seniors = sorted(population.sample_walk_speed("senior", rng) for _ in range(4000))
    assert seniors[int(0.15 * len(seniors))] == pytest.approx(0.92, abs=0.04)  # Gates et al. 2006, p15


def test_no_single_rendered_attribute_gives_the_age_group_away() -> None:
    scs = _set(1500, seed=4)
    age = np.array([s.age_group for s in scs])
    attributes = {"height": [s.height_m for s in scs], "grey_hair": [s.grey_hair for s in scs],
                  "stooped": [s.stooped for s in scs], "cane": [s.cane for s in scs],
                  "speed": [s.ped_speed_mps for s in scs]}
    for name, values in attributes.items():
        acc = tree_accuracy(np.asarray(values, dtype=float).reshape(-1, 1), age, depth=2)
        assert acc < 0.85, (name, acc)
    # but together they carry real information (a describer can do better than chance, chance = 1/3)
    joint = np.column_stack([np.asarray(v, dtype=float) for v in attributes.values()])
    assert tree_accuracy(joint, age, depth=3) > 0.6


def test_children_are_shorter_on_average_yet_overlap_adults() -> None:
    scs = _set(1500, seed=9)
    h = {a: [s.height_m for s in scs if s.age_group == a] for a in ("child", "adult", "senior")}
    assert statistics.fmean(h["child"]) < statistics.fmean(h["senior"]) < statistics.fmean(h["adult"])
    assert max(h["child"]) > min(h["adult"])  # overlap, as in life
