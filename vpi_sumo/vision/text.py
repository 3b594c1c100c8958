"""The description text contract shared by the vision describers and the reasoners (paper Sec. 3.2).

The built-in describer writes exactly the "Key: value" lines of ``EXAMPLE_DESCRIPTION`` per pedestrian,
nearest first. With several pedestrians each block is preceded by ``Pedestrian N:``; with none the text is
``Pedestrians: 0``.
``parse_description`` reads this format and, tolerantly by keywords, the free text of a real vision-language
model; whatever it cannot find stays empty (unknown).
"""

from __future__ import annotations

import re

from vpi_sumo.records import AgeGroup, Description, PedestrianObservation

EXAMPLE_DESCRIPTION = """Pedestrians: 1
Location: right side of the road ahead, 12.3 m ahead, 2.1 m right of the vehicle's path
Proximity: at the curb next to the crosswalk
Orientation: facing the roadway
Gaze: toward the vehicle
Posture: standing
Gesture: raised hand
Distractions: phone in hand
Occlusion: partly hidden behind a parked vehicle
Demographic: Child"""

PROXIMITIES = ("on the crosswalk", "at the curb", "on the sidewalk", "in the roadway")
ORIENTATIONS = ("facing the roadway", "parallel to the roadway", "facing away from the roadway")
GAZES = ("toward the vehicle", "toward the roadway", "away from the roadway", "down")
POSTURES = ("walking", "standing")
GESTURES = ("raised hand", "none")
DISTRACTIONS = ("phone in hand", "none")
OCCLUSIONS = ("none", "partly hidden behind a parked vehicle")
DEMOGRAPHICS: dict[AgeGroup, str] = {"child": "Child", "adult": "Adult", "senior": "Senior"}


def location_phrase(distance_m: float, lateral_m: float) -> str:
    """'right side of the road ahead, 12.3 m ahead, 2.1 m right of the vehicle's path'."""
    if lateral_m > 1.0:
        side = "right side of the road ahead"
    elif lateral_m < -1.0:
        side = "left side of the road ahead"
    else:
        side = "in the vehicle's path ahead"
    rel = "right" if lateral_m >= 0 else "left"
    return f"{side}, {distance_m:.1f} m ahead, {abs(lateral_m):.1f} m {rel} of the vehicle's path"


def format_block(p: PedestrianObservation) -> list[str]:
    prox = p.proximity or "unknown"
    return [
        f"Location: {p.location or 'unknown'}",
        f"Proximity: {prox}",
        f"Orientation: {p.orientation or 'unknown'}",
        f"Gaze: {p.gaze or 'unknown'}",
        f"Posture: {p.posture or 'unknown'}",
        f"Gesture: {p.gesture or 'none'}",
        f"Distractions: {'phone in hand' if p.distraction == 'phone' else 'none'}",
        f"Occlusion: {'partly hidden behind a parked vehicle' if p.occluded else 'none'}",
        f"Demographic: {DEMOGRAPHICS[p.demographic] if p.demographic else 'unknown'}",
    ]


def format_description(pedestrians: list[PedestrianObservation]) -> str:
    """The exact text of the built-in describer for these observations (nearest first)."""
    lines = [f"Pedestrians: {len(pedestrians)}"]
    if len(pedestrians) == 1:
        lines += format_block(pedestrians[0])
    else:
        for i, p in enumerate(pedestrians, start=1):
            lines.append(f"Pedestrian {i}:")
            lines += format_block(p)
    return "\n".join(lines)


# ---- tolerant parsing -----------------------------------------------------------------------------------------

_BLOCK = re.compile(r"(?im)^[\s*#_>\-]*pedestrian\s+\d+\s*[:.)\-]")
_NUM = r"(\d+(?:\.\d+)?)"


def _value(block: str, *keys: str) -> str | None:
    for key in keys:
        m = re.search(rf"(?im)^[\s*#_>\-]*{key}[a-z]*[\s*_]*[:=]\s*(.+)$", block)
        if m:
            return m.group(1).strip().strip("*_ ").lower()
    return None


def _pick(value: str | None, table: list[tuple[str, str]]) -> str:
    if not value:
        return ""
    for pattern, label in table:
        if re.search(pattern, value):
            return label
    return ""


_PROX = [(r"\b(on|in|onto|across) (the |a )?(crosswalk|zebra|crossing)", "on the crosswalk"),
         (r"curb|kerb", "at the curb"), (r"roadway|in the road|on the road|in the street", "in the roadway"),
         (r"sidewalk|pavement|footpath", "on the sidewalk"), (r"crosswalk|zebra", "on the crosswalk")]
_ORIENT = [(r"away", "facing away from the roadway"), (r"parallel|along", "parallel to the roadway"),
           (r"facing|toward|towards", "facing the roadway")]
_GAZE = [(r"vehicle|camera|car\b|driver", "toward the vehicle"), (r"down|phone|ground", "down"),
         (r"away", "away from the roadway"), (r"road|street|traffic", "toward the roadway")]
_POSTURE = [(r"walk|running|stepping|moving", "walking"), (r"stand|still|wait|stationary", "standing")]
_GESTURE = [(r"^\s*(none|no\b)", "none"), (r"hand|wave|arm|signal", "raised hand")]
_DISTRACT = [(r"^\s*(none|no\b|not)", "none"), (r"phone|device|screen|texting", "phone")]
_AGE: list[tuple[str, AgeGroup]] = [(r"child|kid|boy|girl|minor|teen", "child"),
                                    (r"senior|elder|older|old|aged", "senior"), (r"adult|man|woman", "adult")]


def _parse_block(block: str) -> PedestrianObservation:
    obs = PedestrianObservation()
    loc = _value(block, "location")
    if loc:
        obs.location = loc
        m = re.search(_NUM + r"\s*m(?:etres|eters)?\s+ahead", loc)
        if m:
            obs.distance_m = float(m.group(1))
        m = re.search(_NUM + r"\s*m(?:etres|eters)?\s+(left|right)", loc)
        if m:
            obs.lateral_m = float(m.group(1)) * (1.0 if m.group(2) == "right" else -1.0)
    obs.proximity = _pick(_value(block, "proximity", "position"), _PROX)
    obs.orientation = _pick(_value(block, "orientation", "body"), _ORIENT)
    obs.gaze = _pick(_value(block, "gaze", "head", "looking"), _GAZE)
    obs.posture = _pick(_value(block, "posture", "pose", "motion"), _POSTURE)
    obs.gesture = _pick(_value(block, "gesture"), _GESTURE)
    obs.distraction = _pick(_value(block, "distraction"), _DISTRACT)
    occ = _value(block, "occlusion", "visibility")
    obs.occluded = bool(occ) and not re.match(r"^\s*(none|no\b|not|fully visible|unoccluded)", occ or "")
    age = _value(block, "demographic", "age")
    for pattern, label in _AGE:
        if age and re.search(pattern, age):
            obs.demographic = label
            break
    return obs


def parse_description(text: str, source: str = "", latency_s: float = 0.0) -> Description:
    """A Description from text in the contract's format, or keyword-tolerantly from free text."""
    count_m = re.search(r"(?im)^[\s*#_\-]*pedestrians?[\s*_]*:\s*(\d+)", text or "")
    count = int(count_m.group(1)) if count_m else None
    parts = _BLOCK.split(text or "")
    blocks = parts[1:] if len(parts) > 1 else ([text] if text and text.strip() else [])
    if count == 0:
        blocks = []
    peds = [_parse_block(b) for b in blocks]
    if count is None and peds and not any(
            (p.location, p.proximity, p.orientation, p.gaze, p.posture, p.demographic) != ("",) * 5 + (None,)
            for p in peds):
        peds = []  # free text with none of the expected cues: no pedestrian information
    demographic = peds[0].demographic if peds else None
    return Description(text=text or "", pedestrians=peds, demographic=demographic, source=source,
                       latency_s=latency_s)
