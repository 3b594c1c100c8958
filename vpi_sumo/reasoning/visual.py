"""Visual evidence read from a scene description's TEXT (the "Key: value" lines of the built-in describer, or
free text from a real vision-language model).

Parsing is by keywords and tolerant: a line that is missing or unreadable leaves that cue unknown (None)
rather than guessing. With several pedestrians only the first block (the nearest, the target) is read.
Pure functions, no I/O.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import Any

from vpi_sumo.records import AgeGroup

_BLOCK_SPLIT = re.compile(r"(?im)^\s*[*#_\-\s]*pedestrian\s+\d+\s*[:.)-]")
_NUMBER = r"(-?\d+(?:\.\d+)?)"


@dataclass(frozen=True)
class VisualEvidence:
    pedestrian_count: int | None = None
    proximity: str | None = None  # crosswalk | curb | sidewalk | roadway
    orientation: str | None = None  # facing | parallel | away
    gaze: str | None = None  # vehicle | roadway | away | down
    posture: str | None = None  # walking | standing
    gesture: str | None = None  # raised_hand | none
    distraction: str | None = None  # phone | none
    occluded: bool | None = None
    demographic: AgeGroup | None = None
    distance_m: float | None = None
    lateral_m: float | None = None  # + = right

    def known_cues(self) -> int:
        return sum(v is not None for v in (self.proximity, self.orientation, self.gaze, self.posture,
                                           self.gesture, self.distraction))

    def to_json(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _field(block: str, *keys: str) -> str | None:
    """Value of the first ``Key: value`` line whose key matches one of ``keys`` (markdown-tolerant)."""
    for key in keys:
        m = re.search(rf"(?im)^[\s*#_>\-]*{key}[\s*_]*[:=-]\s*(.+)$", block)
        if m:
            return m.group(1).strip().strip("*_ ").lower()
    return None


def _classify(value: str | None, table: list[tuple[str, str]]) -> str | None:
    if not value:
        return None
    for pattern, label in table:
        if re.search(pattern, value):
            return label
    return None


# "at the curb next to the crosswalk" is a curb position: explicit "on/in the crosswalk" first, then curb
_PROXIMITY = [(r"\b(on|in|onto|into|inside|across) (the |a )?(crosswalk|zebra|crossing)", "crosswalk"),
              (r"curb|kerb|edge", "curb"), (r"roadway|in the road|on the road|street", "roadway"),
              (r"sidewalk|pavement|footpath", "sidewalk"), (r"crosswalk|zebra|crossing", "crosswalk")]
_ORIENTATION = [(r"away", "away"), (r"parallel|along", "parallel"), (r"facing|toward|towards|across", "facing")]
_GAZE = [(r"vehicle|camera|car|driver|ego", "vehicle"), (r"down|phone|ground", "down"),
         (r"away", "away"), (r"road|street|traffic|ahead", "roadway")]
_POSTURE = [(r"walk|running|stepping|moving|jog", "walking"), (r"stand|still|wait|stationary", "standing")]
_GESTURE = [(r"^\s*(none|no\b|no gesture)", "none"), (r"hand|wave|arm|signal", "raised_hand")]
_DISTRACTION = [(r"^\s*(none|no\b|not)", "none"), (r"phone|headphone|device|screen|texting", "phone")]
_AGE = [(r"child|kid|boy|girl|minor|young", "child"), (r"senior|elder|older|old|aged", "senior"),
        (r"adult", "adult")]


@lru_cache(maxsize=256)
def parse_description_text(text: str | None) -> VisualEvidence:
    """Read the target pedestrian's cues from a description text; unknown cues stay None (cached: the
    result is immutable and the same text recurs across methods)."""
    if not text or not text.strip():
        return VisualEvidence()
    count = None
    m = re.search(r"(?im)^[\s*#_\-]*pedestrians?[\s*_]*:\s*(\d+)", text)
    if m:
        count = int(m.group(1))
    if count == 0:
        return VisualEvidence(pedestrian_count=0)
    parts = _BLOCK_SPLIT.split(text)
    block = parts[1] if len(parts) > 1 else text

    location = _field(block, "location") or ""
    dist = re.search(_NUMBER + r"\s*m\s*(?:ahead|away|in front)", location)
    lat = re.search(_NUMBER + r"\s*m\s*(left|right)", location)
    lateral = None
    if lat:
        lateral = float(lat.group(1)) * (1.0 if lat.group(2) == "right" else -1.0)

    occ_value = _field(block, "occlusion", "occluded", "visibility")
    occluded = None
    if occ_value is not None:
        occluded = not bool(re.match(r"^\s*(none|no\b|not|fully visible|clear)", occ_value))

    age = _classify(_field(block, "demographic", "age group", "age"), _AGE)
    return VisualEvidence(
        pedestrian_count=count,
        proximity=_classify(_field(block, "proximity", "position"), _PROXIMITY),
        orientation=_classify(_field(block, "orientation", "body orientation", "facing"), _ORIENTATION),
        gaze=_classify(_field(block, "gaze", "head", "looking"), _GAZE),
        posture=_classify(_field(block, "posture", "motion", "movement"), _POSTURE),
        gesture=_classify(_field(block, "gesture", "gestures"), _GESTURE),
        distraction=_classify(_field(block, "distractions?", "distracted"), _DISTRACTION),
        occluded=occluded,
        demographic=age,  # type: ignore[arg-type]
        distance_m=float(dist.group(1)) if dist else None,
        lateral_m=lateral,
    )
