"""The answer parser: tolerant of form, strict on DECISION, never raising."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vpi_sumo.reasoning.parser import classify_age, classify_decision, parse_answer

GOOD = ("VISUAL_ANALYSIS: adult at the curb\nKINEMATIC_ANALYSIS: 0.1 m/s\nDECISION: {d}\n"
        "REASON: waiting\nAGE_GROUP: {a}")


@pytest.mark.parametrize("text, intent", [
    (GOOD.format(d="Yielding", a="Adult"), "yielding"),
    (GOOD.format(d="Non-Yielding", a="Adult"), "non_yielding"),
    (GOOD.format(d="NON YIELDING", a="Adult"), "non_yielding"),
    (GOOD.format(d="**non_yielding**.", a="Adult"), "non_yielding"),
    (GOOD.format(d="Not yielding", a="Adult"), "non_yielding"),
    (GOOD.format(d="yielding (the pedestrian waits)", a="Adult"), "yielding"),
])
def test_decision_values(text, intent):
    parsed = parse_answer(text)
    assert parsed.ok, parsed.error
    assert parsed.intent == intent


def test_markdown_order_case_and_surrounding_text():
    text = ("Sure! Here is my analysis.\n\n```\n- **decision**: Non-Yielding\n"
            "### Reason - the child runs toward the lane\n* kinematic analysis: 2.1 m/s toward the path\n"
            "__Visual_Analysis__: child on the crosswalk\nAge Group: child\n```\nHope this helps.")
    parsed = parse_answer(text)
    assert parsed.ok, parsed.error
    assert parsed.intent == "non_yielding" and parsed.age_group == "child"
    assert parsed.sections["REASON"] == "the child runs toward the lane"
    assert parsed.sections["KINEMATIC_ANALYSIS"] == "2.1 m/s toward the path"


def test_multiline_section_values_are_kept_whole():
    text = ("VISUAL_ANALYSIS: line one\nline two\nKINEMATIC_ANALYSIS: k\nDECISION: Yielding\nREASON: r\n"
            "AGE_GROUP: Senior")
    assert parse_answer(text).sections["VISUAL_ANALYSIS"] == "line one\nline two"


def test_json_answer():
    text = ('{"VISUAL_ANALYSIS": "a", "KINEMATIC_ANALYSIS": "b", "DECISION": "Yielding", "REASON": "c", '
            '"AGE_GROUP": "Senior"}')
    parsed = parse_answer(text)
    assert parsed.ok and parsed.intent == "yielding" and parsed.age_group == "senior"


def test_inline_think_block_is_reasoning_not_answer():
    text = "<think>Is it Yielding? DECISION: Yielding maybe</think>" + GOOD.format(d="Non-Yielding", a="Adult")
    parsed = parse_answer(text)
    assert parsed.ok and parsed.intent == "non_yielding"
    assert "DECISION: Yielding maybe" in parsed.reasoning


def test_leaked_gpt_oss_harmony_channels():
    text = ("<|channel|>analysis<|message|>DECISION: Yielding? no.<|end|><|start|>assistant<|channel|>final"
            "<|message|>" + GOOD.format(d="Non-Yielding", a="Senior") + "<|return|>")
    parsed = parse_answer(text)
    assert parsed.ok and parsed.intent == "non_yielding" and parsed.age_group == "senior"
    assert "DECISION: Yielding? no." in parsed.reasoning


def test_separate_reasoning_field_is_recorded_but_never_decides():
    parsed = parse_answer("", reasoning="DECISION: Yielding")
    assert not parsed.ok and parsed.error == "empty answer"
    assert parsed.reasoning == "DECISION: Yielding"
    ok = parse_answer(GOOD.format(d="Yielding", a="Child"), reasoning="weighing Non-Yielding vs Yielding")
    assert ok.ok and ok.intent == "yielding" and ok.reasoning.startswith("weighing")


@pytest.mark.parametrize("text, error", [
    ("", "empty answer"),
    ("   \n", "empty answer"),
    ("The pedestrian will probably wait.", "no DECISION field"),
    (GOOD.format(d="Yielding | Non-Yielding", a="Adult"), "exactly one"),
    (GOOD.format(d="Yielding or Non-Yielding", a="Adult"), "exactly one"),
    (GOOD.format(d="unclear", a="Adult"), "exactly one"),
    (GOOD.format(d="", a="Adult"), "exactly one"),
    (GOOD.format(d="Yielding", a="Adult") + "\nDECISION: Non-Yielding", "disagree"),
    ("DECISION: Yielding", "missing mandatory section"),
    ("VISUAL_ANALYSIS: a\nDECISION: Yielding\nREASON: r", "KINEMATIC_ANALYSIS"),
])
def test_invalid_answers_fail_with_a_reason(text, error):
    parsed = parse_answer(text)
    assert not parsed.ok
    assert parsed.intent is None
    assert error in parsed.error


def test_sections_can_be_optional():
    parsed = parse_answer("DECISION: Yielding", require_sections=False)
    assert parsed.ok and parsed.intent == "yielding"


def test_repeated_consistent_decision_is_fine():
    assert parse_answer(GOOD.format(d="Yielding", a="Adult") + "\nDecision: yielding").ok


@pytest.mark.parametrize("value, age", [("Child", "child"), ("senior (over 65)", "senior"),
                                        ("an older adult", "senior"), ("Adult", "adult"),
                                        ("Child or Adult", None), ("unknown", None)])
def test_age_group(value, age):
    assert classify_age(value) == age


def test_missing_age_is_not_a_failure():
    text = GOOD.format(d="Yielding", a="").replace("AGE_GROUP: ", "")
    parsed = parse_answer(text)
    assert parsed.ok and parsed.age_group is None


# ----------------------------------------------------------------------------------------------------------
# property-based: thousands of generated answers, never an exception, and the right class when well-formed
# ----------------------------------------------------------------------------------------------------------

KEYS = ["VISUAL_ANALYSIS", "KINEMATIC_ANALYSIS", "DECISION", "REASON", "AGE_GROUP"]
safe_text = st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\n:"),
                    max_size=40).filter(lambda s: "yield" not in s.lower() and "decision" not in s.lower()
                                        and "<" not in s)


def _key_variant(key: str, style: int, case: int) -> str:
    words = key.split("_")
    joined = [" ".join(words), "_".join(words), "-".join(words)][style % 3]
    joined = [joined.upper(), joined.lower(), joined.title()][case % 3]
    return joined


@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=400), st.one_of(st.none(), st.text(max_size=100)))
def test_arbitrary_text_never_raises(content, reasoning):
    parsed = parse_answer(content, reasoning)
    assert parsed.ok == (parsed.intent is not None)
    if not parsed.ok:
        assert parsed.error


@settings(max_examples=700, deadline=None)
@given(
    order=st.permutations(KEYS),
    intent=st.sampled_from(["yielding", "non_yielding"]),
    decision_form=st.integers(0, 5),
    key_style=st.integers(0, 2), key_case=st.integers(0, 2),
    bold=st.booleans(), bullet=st.sampled_from(["", "- ", "* ", "## ", "1. "]),
    sep=st.sampled_from([":", " :", " - ", "="]),
    values=st.lists(safe_text, min_size=5, max_size=5),
    before=safe_text, after=safe_text,
    age=st.sampled_from(["Child", "Adult", "Senior"]),
)
def test_well_formed_answers_in_any_form_parse_to_their_class(order, intent, decision_form, key_style, key_case,
                                                              bold, bullet, sep, values, before, after, age):
    forms = {"yielding": ["Yielding", "yielding", "YIELDING", "**Yielding**", "Yielding.", "`yielding`"],
             "non_yielding": ["Non-Yielding", "non-yielding", "NON_YIELDING", "**Non-Yielding**",
                              "Non Yielding.", "`non-yielding`"]}
    lines = [before]
    for i, key in enumerate(order):
        name = _key_variant(key, key_style, key_case)
        if bold:
            name = f"**{name}**"
        if key == "DECISION":
            value = forms[intent][decision_form]
        elif key == "AGE_GROUP":
            value = age
        else:
            value = "x " + values[i]  # content may be any text; markup-only values count as empty
        lines.append(f"{bullet}{name}{sep} {value}")
    lines.append(after)
    parsed = parse_answer("\n".join(lines))
    assert parsed.ok, (parsed.error, lines)
    assert parsed.intent == intent
    assert parsed.age_group == age.lower()


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(["Yielding / Non-Yielding", "Yielding or Non-Yielding", "Non-Yielding, Yielding",
                        "maybe", "?", "N/A", "unsure yet"]),
       st.text(max_size=60).filter(lambda s: "\n" not in s and "yield" not in s.lower()))
def test_ambiguous_decisions_never_pass(value, noise):
    parsed = parse_answer(GOOD.format(d=value + " " + noise, a="Adult"))
    assert not parsed.ok and parsed.intent is None
    assert classify_decision(value) is None
