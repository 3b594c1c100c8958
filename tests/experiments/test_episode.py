"""Closed-loop episodes on the network fixtures (libsumo)."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

from vpi_sumo.evaluation import paper
from vpi_sumo.experiments.config import config_from_dict
from vpi_sumo.experiments.episode import EpisodeRunner
from vpi_sumo.simulation.network import load_layout
from vpi_sumo.simulation.scenario import BEHAVIOURS, intent_for
from vpi_sumo.simulation.world import EpisodeWorld, SumoSession

REPO = Path(__file__).resolve().parents[2]


def make_config(scenarios: list[dict], methods: list[str], **sections) -> object:
    raw = {"experiment": {"name": "t", "seed": 1}, "scenarios": {"list": scenarios}, "methods": {"run": methods},
           "output": {"frames": False}, **sections}
    return config_from_dict(raw, base_dir=REPO)


@pytest.fixture(scope="module")
def runner_factory():
    runners = []

    def make(config):
        r = EpisodeRunner(config)
        runners.append(r)
        return r

    yield make
    for r in runners:
        r.close()


def tier_sequence(steps) -> list[tuple[str, int]]:
    seq: list[tuple[str, int]] = []
    for s in steps:
        if not seq or seq[-1] != (s.mode, s.tier):
            seq.append((s.mode, s.tier))
    return seq


def test_oracle_non_yielding_adult_at_30_kmh_stops_without_collision(runner_factory) -> None:
    sc = {"id": "ny-adult", "seed": 5, "age_group": "adult", "intent": "non_yielding", "behaviour": "cross",
          "ego_speed_kmh": 30.0, "ped_speed_mps": 1.4, "gap_s": 1.5}
    cfg = make_config([sc], ["oracle"])
    out = runner_factory(cfg).run(cfg.scenarios[0], "oracle")
    row = out.row
    assert row["triggered"] == 1 and row["pred_intent"] == "non_yielding" and row["pred_age"] == "adult"
    assert row["collision"] == 0 and row["braked"] == 1 and row["error"] == ""
    seq = tier_sequence(out.steps)
    assert seq[0] == ("AUTOPILOT", 0)
    # braking escalates through the Table 2 tiers as d shrinks, never skipping back, then resumes
    emergency = [tier for mode, tier in seq if mode == "EMERGENCY"]
    assert emergency == sorted(emergency) and len(emergency) >= 2
    assert seq[-1] == ("AUTOPILOT", 0)
    # at the trigger the mode switches on the same step
    k = next(i for i, s in enumerate(out.steps) if s.triggered)
    assert out.steps[k].mode == "EMERGENCY"
    assert out.steps[k].state.distance < 15.0 and out.steps[k].in_junction


def test_yielding_pass_keeps_speed_and_matches_paper_baseline(runner_factory) -> None:
    sc = {"id": "y", "seed": 6, "age_group": "child", "intent": "yielding", "behaviour": "wait",
          "ego_speed_kmh": 28.2, "ped_speed_mps": 1.2}
    cfg = make_config([sc], ["oracle"])
    out = runner_factory(cfg).run(cfg.scenarios[0], "oracle")
    assert out.row["braked"] == 0 and out.row["speed_maintained"] == 1 and out.row["min_ttc_s"] == ""
    # the paper's no-pedestrian traversal at 28.2 km/h (Tables 9-10), reached by a yielding encounter too
    assert out.row["traversal_time_s"] == pytest.approx(paper.NO_PEDESTRIAN_TRAVERSAL_S, abs=0.1)


def behaviour_cases():
    params = {"cross": {}, "dash": {"dash_speed_mps": 3.5, "onset_s": 0.2}, "wait": {"go_after_pass": 1},
              "walk_along": {}, "false_start": {"step_out_m": 1.2}, "reverse": {"step_out_m": 2.0},
              "stand_in_lane": {}, "stop_short": {}, "walk_in_lane": {}}
    cases = []
    for b in BEHAVIOURS:
        for variant in ({}, {"stop_in_corridor": 1}, {"stop_in_corridor": 0}):
            if b in ("hesitate", "stop_mid"):
                if not variant:
                    continue
                p = {**variant, **({"pause_s": 1.5} if b == "hesitate" else {"stop_s": 1.5})}
            elif variant:
                continue
            else:
                p = params[b]
            cases.append((b, p))
    return cases


@pytest.mark.parametrize(("behaviour", "params"), behaviour_cases())
def test_every_behaviour_label_matches_its_outcome_in_sumo(runner_factory, behaviour: str, params: dict) -> None:
    """The ground-truth intent is what the pedestrian does after the trigger: entering the ego's corridor
    ahead of it (non-yielding) or not. Checked for braking (oracle) and non-braking-by-default (rule) egos,
    across ages and speeds."""
    intent = intent_for(behaviour, params)
    side = "left" if behaviour == "stop_mid" and intent == "yielding" else "right"
    scenarios = []
    for i, (age, kmh) in enumerate(itertools.product(("child", "adult", "senior"), (25.0, 34.0))):
        scenarios.append({"id": f"{behaviour}-{i}", "seed": 40 + i, "age_group": age, "intent": intent,
                          "behaviour": behaviour, "behaviour_params": params, "ego_speed_kmh": kmh,
                          "ped_speed_mps": {"child": 1.5, "adult": 1.4, "senior": 1.0}[age], "start_side": side,
                          "start_back_m": 0.8, "gap_s": 1.5,
                          **({"lateral_offset_m": 0.3} if behaviour == "stand_in_lane" else {}),
                          **({"crossing_at_m": 30.0} if behaviour == "walk_in_lane" else {})})
    zone = {"perception": {"trigger_zone": "route"}} if behaviour == "walk_in_lane" else {}
    cfg = make_config(scenarios, ["oracle", "rule_based"], **zone)
    runner = runner_factory(cfg)
    for sc in cfg.scenarios:
        for method in ("oracle", "rule_based"):
            row = runner.run(sc, method).row
            assert row["triggered"] == 1, (sc.id, method)
            assert row["intent_outcome"] == intent, (sc.id, method, row)


def test_same_seed_gives_identical_episodes(runner_factory) -> None:
    sc = {"id": "det", "seed": 9, "age_group": "senior", "intent": "non_yielding", "behaviour": "hesitate",
          "behaviour_params": {"pause_s": 1.0, "stop_in_corridor": 1}, "bystanders": 2,
          "background_traffic": True}
    cfg = make_config([sc], ["rule_based"])
    a = runner_factory(cfg).run(cfg.scenarios[0], "rule_based")
    b = runner_factory(cfg).run(cfg.scenarios[0], "rule_based")
    assert a.row == b.row
    assert [s.to_row() for s in a.steps] == [s.to_row() for s in b.steps]


def test_commanded_deceleration_is_exact_up_to_1g() -> None:
    """The ego's speed falls by exactly a*dt per step under a commanded 1 g (speed-mode bit 2 cleared)."""
    cfg = make_config([{"id": "d", "ego_speed_kmh": 36.0, "ego_start_m": 100.0, "behaviour": "wait",
                        "intent": "yielding"}], ["oracle"])
    layout = load_layout(cfg.network)
    session = SumoSession()
    try:
        world = EpisodeWorld(session, layout, cfg.scenarios[0], net_file=cfg.network, step_length=0.05,
                             sumo_seed=1, corridor_half_width=1.5, native_yielding=False)
        for _ in range(10):
            world.step()
        v = world.ego_read()[2]
        assert v == pytest.approx(10.0, abs=1e-6)
        decel = 9.81
        speeds = [v]
        while speeds[-1] > 0.5:
            world.command_ego(max(0.0, speeds[-1] - decel * 0.05))
            world.step()
            speeds.append(world.ego_read()[2])
        diffs = [(a - b) / 0.05 for a, b in zip(speeds[:-1], speeds[1:], strict=True)]
        assert all(d == pytest.approx(decel, abs=1e-6) for d in diffs[:-1])
    finally:
        session.close()


def test_no_pedestrian_baseline_never_triggers(runner_factory) -> None:
    sc = {"id": "np", "ego_speed_kmh": 28.2, "behaviour": "cross", "intent": "non_yielding"}
    cfg = make_config([sc], ["oracle"], simulation={"pedestrian": False})
    row = runner_factory(cfg).run(cfg.scenarios[0], "oracle").row
    assert row["triggered"] == 0 and row["braked"] == 0
    assert row["traversal_time_s"] == pytest.approx(paper.NO_PEDESTRIAN_TRAVERSAL_S, abs=0.1)


def test_buffer_starts_at_the_scripted_start_without_a_placement_jump(runner_factory) -> None:
    sc = {"id": "jump", "seed": 3, "behaviour": "wait", "intent": "yielding", "start_along_m": 3.0}
    cfg = make_config([sc], ["oracle"])
    out = runner_factory(cfg).run(cfg.scenarios[0], "oracle")
    states = out.buffer.states
    speeds = [(s.ped_vx ** 2 + s.ped_vy ** 2) ** 0.5 for s in states]
    assert max(speeds) < 3.0  # a walking pedestrian; SUMO's spawn point would show as a jump of 18+ m/s


def test_generated_fair_world_labels_hold_in_sumo_whatever_the_ego_does(runner_factory) -> None:
    """Dataset 1's generator (every trigger state, both sides, runners, road standers): the label is what the
    pedestrian does, both when the ego never brakes and when it brakes for the true intent (oracle, safe)."""
    from vpi_sumo.simulation.encounters import STATES

    raw = {"experiment": {"name": "t", "seed": 1},
           "scenarios": {"generate": {"count": 48, "seed": 23, "dataset": "dataset1",
                                      "ambiguity": {"clear": 1, "moderate": 1, "high": 1}}},
           "methods": {"run": ["no_brake", "oracle_safe"],
                       "oracle_safe": {"reasoner": "oracle", "preset": "safe"}},
           "output": {"frames": False}}
    cfg = config_from_dict(raw, base_dir=REPO)
    behaviours = {s.behaviour for s in cfg.scenarios}
    assert {"cross", "dash", "stop_short", "wait", "walk_along"} <= behaviours and len(STATES) == 4
    assert {s.start_side for s in cfg.scenarios} == {"left", "right"}
    runner = runner_factory(cfg)
    for sc in cfg.scenarios:
        for method in ("no_brake", "oracle_safe"):
            row = runner.run(sc, method).row
            assert row["intent_outcome"] == sc.intent, (sc.id, sc.behaviour, sc.start_side, method)
            if method == "oracle_safe":
                assert row["collision"] == 0, (sc.id, sc.behaviour)
