"""The cue model carries partial, not perfect, information about intent."""

from __future__ import annotations

from vpi_sumo.simulation.cues import CUE_PROBABILITIES, CueModel, sample_profile


def rate(intent: str, ambiguity: str, cue: str, n: int = 3000) -> float:
    return sum(getattr(sample_profile(intent, ambiguity, "adult", seed), cue) for seed in range(n)) / n


def test_sampled_rates_follow_the_table() -> None:
    for (intent, amb), probs in CUE_PROBABILITIES.items():
        for cue in ("looks", "phone", "hand", "faces_road"):
            assert abs(rate(intent, amb, cue) - probs[cue]) < 0.04


def test_cues_are_informative_but_not_perfect() -> None:
    # at clear ambiguity each cue separates the intents, yet none is a sure sign
    for cue in ("looks", "phone", "faces_road"):
        y, ny = rate("yielding", "clear", cue), rate("non_yielding", "clear", cue)
        assert abs(y - ny) > 0.25 and 0.02 < y < 0.98 and 0.02 < ny < 0.98
    # at high ambiguity the looking cue points the wrong way
    assert rate("non_yielding", "high", "looks") > rate("yielding", "high", "looks")


def test_gaze_turns_to_the_ego_when_checking_traffic() -> None:
    seed = next(s for s in range(500) if sample_profile("yielding", "clear", "adult", s).looks
                and not sample_profile("yielding", "clear", "adult", s).phone)
    model = CueModel(sample_profile("yielding", "clear", "adult", seed), seed)
    cues = model.cues_at(1.0, 0.05, moving=False, motion_heading=270.0, road_heading=270.0, along_heading=180.0,
                         ped_xy=(8.0, 10.0), ego_xy=(1.75, -5.0), phase="wait")
    # the ego is to the south-south-west: heading ~ 202 degrees; the head turns toward it
    assert 190.0 < cues.gaze_heading_deg < 215.0
    assert cues.posture == "standing"


def test_moving_pedestrian_faces_its_motion_and_is_walking() -> None:
    model = CueModel(sample_profile("non_yielding", "clear", "child", 3), 3)
    cues = model.cues_at(2.0, 0.05, moving=True, motion_heading=270.0, road_heading=270.0, along_heading=180.0,
                         ped_xy=(5.0, 9.5), ego_xy=(1.75, 0.0), phase="cross")
    assert cues.body_heading_deg == 270.0 and cues.posture == "walking"
