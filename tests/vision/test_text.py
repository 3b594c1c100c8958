from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from vpi_sumo.records import PedestrianObservation
from vpi_sumo.vision.text import (
    EXAMPLE_DESCRIPTION,
    GAZES,
    ORIENTATIONS,
    POSTURES,
    PROXIMITIES,
    format_description,
    location_phrase,
    parse_description,
)

EXAMPLE = EXAMPLE_DESCRIPTION


def obs(**kw) -> PedestrianObservation:
    base = dict(location=location_phrase(12.3, 2.1), distance_m=12.3, lateral_m=2.1,
                proximity="at the curb next to the crosswalk", orientation="facing the roadway",
                gaze="toward the vehicle", posture="standing", gesture="raised hand", distraction="phone",
                occluded=True, demographic="child")
    base.update(kw)
    return PedestrianObservation(**base)


def test_exact_contract_text() -> None:
    assert format_description([obs()]) == EXAMPLE
    assert format_description([]) == "Pedestrians: 0"


def test_several_pedestrians_are_numbered_blocks_and_round_trip() -> None:
    text = format_description([obs(), obs(location=location_phrase(20.0, -4.0), demographic="senior",
                                          occluded=False, distraction="none", gesture="none")])
    lines = text.splitlines()
    assert lines[0] == "Pedestrians: 2" and lines[1] == "Pedestrian 1:" and lines[11] == "Pedestrian 2:"
    d = parse_description(text)
    assert d.pedestrian_count == 2 and d.demographic == "child"
    second = d.pedestrians[1]
    assert (second.distance_m, second.lateral_m, second.demographic) == (20.0, -4.0, "senior")
    assert not second.occluded and second.distraction == "none" and second.gesture == "none"


def test_parse_the_exact_format() -> None:
    p = parse_description(EXAMPLE).pedestrians[0]
    assert (p.distance_m, p.lateral_m) == (12.3, 2.1)
    assert (p.proximity, p.orientation, p.gaze, p.posture) == (
        "at the curb", "facing the roadway", "toward the vehicle", "standing")
    assert (p.gesture, p.distraction, p.occluded, p.demographic) == ("raised hand", "phone", True, "child")


def test_free_text_is_read_by_keywords_and_gaps_stay_unknown() -> None:
    d = parse_description("- **Pedestrians**: 1\n- **Posture**: Walking briskly\n- **Age**: elderly woman")
    p = d.pedestrians[0]
    assert p.posture == "walking" and d.demographic == "senior"
    assert p.gaze == "" and p.orientation == "" and p.distance_m is None
    assert parse_description("Pedestrians: 0").pedestrian_count == 0
    assert parse_description("The street is empty and wet.").pedestrian_count == 0
    assert parse_description("").pedestrian_count == 0


@given(st.lists(st.tuples(
    st.floats(0.5, 80.0), st.floats(-30.0, 30.0), st.sampled_from(PROXIMITIES), st.sampled_from(ORIENTATIONS),
    st.sampled_from(GAZES), st.sampled_from(POSTURES), st.booleans(), st.booleans(), st.booleans(),
    st.sampled_from(["child", "adult", "senior"])), min_size=0, max_size=4))
def test_format_then_parse_round_trips(rows) -> None:
    peds = [PedestrianObservation(location=location_phrase(z, x), proximity=prox, orientation=o, gaze=g,
                                  posture=post, gesture="raised hand" if hand else "none",
                                  distraction="phone" if phone else "none", occluded=occ, demographic=age)
            for z, x, prox, o, g, post, hand, phone, occ, age in rows]
    d = parse_description(format_description(peds))
    assert d.pedestrian_count == len(peds)
    for want, got, (z, x, *_) in zip(peds, d.pedestrians, rows, strict=True):
        assert (got.proximity, got.orientation, got.gaze, got.posture) == (
            want.proximity, want.orientation, want.gaze, want.posture)
        assert (got.gesture, got.distraction, got.occluded, got.demographic) == (
            want.gesture, want.distraction, want.occluded, want.demographic)
        assert got.distance_m == round(z, 1) and got.lateral_m == round(abs(x), 1) * (1 if x >= 0 else -1)
