"""The renderer's colour palette (BGR uint8), shared with the built-in describer.

The synthetic world is drawn flat-shaded without anti-aliasing, so every surface keeps a known colour. The
palette is chosen so that pedestrian clothing is the only strongly saturated thing in a frame: vehicles are
desaturated (``vehicle_colour``), markings and buildings are pale or earthy. That is the "known camera model"
the pixels-only describer relies on, in the same way a trained detector relies on what people look like.
"""

from __future__ import annotations

import colorsys

Colour = tuple[int, int, int]

SKY: Colour = (235, 206, 170)
HORIZON_HAZE: Colour = (215, 200, 185)
TERRAIN: Colour = (105, 140, 120)  # verges / unbuilt ground beyond the sidewalks
ASPHALT: Colour = (72, 72, 72)
JUNCTION: Colour = (78, 78, 78)
LANE_MARK: Colour = (232, 232, 232)
CENTRE_LINE: Colour = (80, 180, 210)  # pale yellow: saturation kept below the clothing threshold
ZEBRA: Colour = (240, 240, 240)
SIDEWALK: Colour = (160, 172, 178)
WALKING_AREA: Colour = (150, 165, 172)
CURB: Colour = (205, 205, 200)
BUILDING_WALLS: tuple[Colour, ...] = ((92, 112, 150), (110, 120, 128), (84, 100, 128), (120, 135, 150))
WINDOW: Colour = (120, 95, 70)

GLASS: Colour = (70, 55, 45)
TYRE: Colour = (28, 28, 28)

# pedestrian figure: clothing is fully saturated (the segmentation key), skin and hair are not
SHIRTS: tuple[Colour, ...] = ((200, 0, 200), (0, 170, 0), (210, 0, 140))
PANTS: Colour = (170, 50, 0)
SHOES: Colour = (10, 10, 125)
BACKPACK: Colour = (0, 110, 230)
PHONE: Colour = (255, 255, 0)  # a lit screen
SKIN: Colour = (135, 165, 215)
EYES: Colour = (40, 30, 30)
HAIR_DARK: Colour = (30, 45, 75)
HAIR_GREY: Colour = (200, 190, 215)  # silver: kept apart from the white road markings
CANE: Colour = (40, 60, 90)

# the clothing saturation threshold the describer uses (HSV S in 0..255); every non-clothing colour stays below
CLOTHING_MIN_SAT = 170
CLOTHING_MIN_VAL = 60
VEHICLE_MAX_SAT = 0.45


def shade(colour: Colour, factor: float) -> Colour:
    """Scale brightness, keeping the hue and saturation (a flat-shaded face)."""
    return tuple(int(max(0, min(255, round(c * factor)))) for c in colour)  # type: ignore[return-value]


def vehicle_colour(colour: Colour) -> Colour:
    """Vehicle paint with its saturation capped so no vehicle can pass for clothing."""
    b, g, r = (c / 255.0 for c in colour)
    h, s, v = colorsys.rgb_to_hsv(r, g, b)
    r2, g2, b2 = colorsys.hsv_to_rgb(h, min(s, VEHICLE_MAX_SAT), max(0.25, min(v, 0.9)))
    return int(round(b2 * 255)), int(round(g2 * 255)), int(round(r2 * 255))
