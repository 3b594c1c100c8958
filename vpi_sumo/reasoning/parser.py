"""Parse a reasoning model's answer into the output schema (paper Sec. 3.2).

Tolerant of form: markdown (bold, headings, bullets, code fences), any case, any field order, text around the
fields, ``KEY: value`` or ``KEY - value`` or a JSON object, ``<think>...</think>`` blocks inline and a separate
reasoning field (which is recorded, never parsed for the decision: a model may weigh both classes while
thinking). Strict on substance: DECISION must name exactly one class. A missing, ambiguous or invalid DECISION
(or a missing mandatory section, when required) yields ``ok = False`` with the reason, which the reasoner
turns into the conservative fallback (Non-Yielding).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field

from vpi_sumo.records import AgeGroup, Intent

SECTIONS = ("VISUAL_ANALYSIS", "KINEMATIC_ANALYSIS", "DECISION", "REASON")
ALL_KEYS = SECTIONS + ("AGE_GROUP",)

_THINK = re.compile(r"<(think|thinking|reasoning)>(.*?)(</\1>|$)", re.S | re.I)
# a key: optional markdown/bullets before, words joined by space/underscore/hyphen, optional markdown after,
# then ':' or ' - ' or '='
_KEY_WORDS = {
    "VISUAL_ANALYSIS": r"visual[\s_-]*analysis",
    "KINEMATIC_ANALYSIS": r"kinematic[s]?[\s_-]*analysis",
    "DECISION": r"(?:final[\s_-]*)?decision",
    "REASON": r"reason(?:ing)?",
    "AGE_GROUP": r"(?:inferred[\s_-]*)?age[\s_-]*group",
}
_KEY_LINE = re.compile(
    r"^[ \t>*#_\-`\d.)]*(?:\*\*|__)?\s*(" + "|".join(f"(?P<{k}>{v})" for k, v in _KEY_WORDS.items()) +
    r")\s*(?:\*\*|__)?\s*(?::|=|\s-\s|\s–\s)\s*(?:\*\*|__)?",
    re.I | re.M,
)
_NON_YIELD = re.compile(
    r"\bnon[\s_\-‐–]*yield(?:ing|s)?\b|\bnot[\s_\-]+yield(?:ing)?\b|\bwill\s+not\s+yield\b", re.I)
_YIELD = re.compile(r"\byield(?:ing|s)?\b", re.I)


@dataclass
class ParsedAnswer:
    ok: bool
    intent: Intent | None = None
    age_group: AgeGroup | None = None
    sections: dict[str, str] = field(default_factory=dict)
    error: str = ""
    reasoning: str = ""  # thinking text, from the server's field and/or inline <think> blocks


def _strip_markup(text: str) -> str:
    text = re.sub(r"```[a-zA-Z]*", "", text)
    return text.replace("\r\n", "\n")


def _clean_value(value: str) -> str:
    return re.sub(r"[*_`#]+", "", value).strip().strip("\"'").strip()


def _from_json(text: str) -> dict[str, list[str]] | None:
    """Fields from a JSON object anywhere in the text (models asked for text sometimes answer JSON)."""
    start = text.find("{")
    end = text.rfind("}")
    if start < 0 or end <= start:
        return None
    try:
        obj = json.loads(text[start:end + 1])
    except (json.JSONDecodeError, ValueError):
        return None
    if not isinstance(obj, dict):
        return None
    out: dict[str, list[str]] = {}
    for raw_key, value in obj.items():
        norm = re.sub(r"[\s\-]+", "_", str(raw_key)).upper()
        for key in ALL_KEYS:
            if norm == key or (key == "AGE_GROUP" and norm in ("AGE", "AGEGROUP")):
                out.setdefault(key, []).append(str(value))
    return out or None


def _from_lines(text: str) -> dict[str, list[str]]:
    matches = list(_KEY_LINE.finditer(text))
    out: dict[str, list[str]] = {}
    for i, m in enumerate(matches):
        key = next(k for k in _KEY_WORDS if m.group(k) is not None)
        end = matches[i + 1].start() if i + 1 < len(matches) else len(text)
        out.setdefault(key, []).append(text[m.end():end].strip())
    return out


def classify_decision(value: str) -> Intent | None:
    """Exactly one class named in a DECISION value, else None (both, neither, or a template echo)."""
    v = _clean_value(value).split("\n")[0]
    non = len(_NON_YIELD.findall(v))
    stripped = _NON_YIELD.sub(" ", v)
    yes = len(_YIELD.findall(stripped))
    if non and not yes:
        return "non_yielding"
    if yes and not non:
        return "yielding"
    return None


def classify_age(value: str) -> AgeGroup | None:
    v = _clean_value(value).lower()
    found = [g for g, pat in (("child", r"\bchild(ren)?\b|\bminor\b|\bkid\b"), ("adult", r"\badult\b"),
                                ("senior", r"\bsenior\b|\belderly\b|\bolder adult\b"))
             if re.search(pat, v)]
    if found == ["adult", "senior"] and re.search(r"older adult", v):
        found = ["senior"]
    return found[0] if len(found) == 1 else None  # type: ignore[return-value]


def parse_answer(content: str | None, reasoning: str | None = None, *,
                 require_sections: bool = True) -> ParsedAnswer:
    """Parse one answer; never raises."""
    thinking = [reasoning.strip()] if reasoning and reasoning.strip() else []
    text = content or ""
    if not isinstance(text, str):
        text = str(text)
    for m in _THINK.finditer(text):
        thinking.append(m.group(2).strip())
    text = _THINK.sub("", text)
    # gpt-oss served without a reasoning parser leaks its harmony channels into the content
    if "<|channel|>final<|message|>" in text:
        analysis, _, text = text.rpartition("<|channel|>final<|message|>")
        thinking.append(re.sub(r"<\|[a-z_]+\|>", " ", analysis).strip())
        text = re.sub(r"<\|(end|return|call)\|>.*$", "", text, flags=re.S)
    think_text = "\n\n".join(t for t in thinking if t)
    text = _strip_markup(text).strip()
    if not text:
        return ParsedAnswer(ok=False, error="empty answer", reasoning=think_text)

    fields = _from_lines(text)
    if "DECISION" not in fields:
        fields = _from_json(text) or fields
    sections = {k: _clean_value(v[0]) for k, v in fields.items()}
    age = classify_age(fields["AGE_GROUP"][0]) if "AGE_GROUP" in fields else None

    def fail(error: str) -> ParsedAnswer:
        return ParsedAnswer(ok=False, age_group=age, sections=sections, error=error, reasoning=think_text)

    if "DECISION" not in fields:
        return fail("no DECISION field")
    intents = {classify_decision(v) for v in fields["DECISION"]}
    if None in intents:
        bad = next(v for v in fields["DECISION"] if classify_decision(v) is None)
        return fail(f"DECISION does not name exactly one of Yielding / Non-Yielding: {bad[:80]!r}")
    if len(intents) > 1:
        return fail("several DECISION fields that disagree")
    if require_sections:
        missing = [k for k in SECTIONS if k != "DECISION" and not sections.get(k)]
        if missing:
            return fail(f"missing mandatory section(s): {', '.join(missing)}")
    return ParsedAnswer(ok=True, intent=intents.pop(), age_group=age, sections=sections, reasoning=think_text)
