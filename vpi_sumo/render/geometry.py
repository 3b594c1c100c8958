"""Static scene geometry read from any SUMO ``.net.xml`` (with sumolib): what the renderers draw under the actors.

Everything is reduced once per network file to flat ground polygons in draw order (verge, sidewalks, walking
areas, junction, lanes, curbs, markings, zebra stripes) plus box-shaped building blocks in the free space
beyond the sidewalks. Lane markings are derived from the lane shapes: dashed dividers between same-direction
lanes, a solid centre line where an edge has an opposite edge, curbs where a driving lane meets a sidewalk.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from vpi_sumo.errors import InputError
from vpi_sumo.render import palette

Polygon = np.ndarray  # (N, 2) float64, world metres

DASH_M = 3.0
GAP_M = 6.0
MARK_WIDTH_M = 0.15
CURB_WIDTH_M = 0.3
ZEBRA_STRIPE_M = 0.5
BUILDING_SETBACK_M = 4.0
BLOCK_M = 36.0
ALLEY_M = 6.0


@dataclass(frozen=True)
class Building:
    footprint: Polygon  # (4, 2) counter-clockwise
    height: float
    colour: palette.Colour


@dataclass
class SceneGeometry:
    """Ground layers in painter's order, buildings, and the region polygons used for classification."""

    source: str
    bounds: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax
    centre: tuple[float, float]  # the main junction
    layers: list[tuple[str, palette.Colour, list[Polygon]]] = field(default_factory=list)
    buildings: list[Building] = field(default_factory=list)
    road_polys: list[Polygon] = field(default_factory=list)  # driving lanes + junction areas
    sidewalk_polys: list[Polygon] = field(default_factory=list)  # sidewalks + walking areas
    crossing_polys: list[Polygon] = field(default_factory=list)
    curb_lines: list[Polygon] = field(default_factory=list)  # road edge polylines next to a sidewalk

    def layer(self, name: str) -> list[Polygon]:
        for n, _, polys in self.layers:
            if n == name:
                return polys
        return []


# ---- pure polyline helpers ------------------------------------------------------------------------------------

def _left_normals(pts: np.ndarray) -> np.ndarray:
    """Per-vertex unit left normals of a polyline (averaged over the adjacent segments)."""
    seg = np.diff(pts, axis=0)
    seg /= np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-9)
    n_seg = np.stack([-seg[:, 1], seg[:, 0]], axis=1)
    n = np.empty_like(pts)
    n[0] = n_seg[0]
    n[-1] = n_seg[-1]
    if len(pts) > 2:
        avg = n_seg[:-1] + n_seg[1:]
        avg /= np.maximum(np.linalg.norm(avg, axis=1, keepdims=True), 1e-9)
        n[1:-1] = avg
    return n


def offset_polyline(pts: np.ndarray, offset: float) -> np.ndarray:
    """Polyline shifted ``offset`` metres to its left (negative = right)."""
    return pts + _left_normals(pts) * offset


def strip_polygon(pts: np.ndarray, left: float, right: float) -> Polygon:
    """The band between two offsets of a polyline (offsets measured to the left), as a closed polygon."""
    a = offset_polyline(pts, left)
    b = offset_polyline(pts, right)
    return np.vstack([a, b[::-1]])


def dashes(pts: np.ndarray, dash: float, gap: float) -> list[np.ndarray]:
    """Sub-polylines of length ``dash`` every ``dash + gap`` metres along ``pts``."""
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = cum[-1]
    out = []
    s = gap / 2.0
    while s < total:
        e = min(s + dash, total)
        ss = np.linspace(s, e, 2)
        xs = np.interp(ss, cum, pts[:, 0])
        ys = np.interp(ss, cum, pts[:, 1])
        out.append(np.stack([xs, ys], axis=1))
        s += dash + gap
    return out


def point_in_polygon(x: float, y: float, poly: Polygon) -> bool:
    return cv2.pointPolygonTest(poly.astype(np.float32).reshape(-1, 1, 2), (float(x), float(y)), False) >= 0


def distance_to_polyline(x: float, y: float, pts: np.ndarray) -> float:
    p = np.array([x, y])
    a = pts[:-1]
    b = pts[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0, 1)
    proj = a + ab * t[:, None]
    return float(np.min(np.linalg.norm(proj - p, axis=1)))


def zebra_stripes(centre: np.ndarray, width: float, stripe: float = ZEBRA_STRIPE_M) -> list[Polygon]:
    """Zebra bars: ``stripe`` wide along the crossing, spanning its ``width``, one every two stripe widths."""
    out = []
    for piece in dashes(centre, stripe, stripe):
        out.append(strip_polygon(piece, width / 2.0 - 0.2, -width / 2.0 + 0.2))
    return out


def classify_ground(geometry: SceneGeometry, x: float, y: float, curb_m: float = 0.8) -> str:
    """Ground truth of a point's proximity class, in the description's words."""
    if any(point_in_polygon(x, y, p) for p in geometry.crossing_polys):
        return "on the crosswalk"
    if any(point_in_polygon(x, y, p) for p in geometry.sidewalk_polys):
        if geometry.curb_lines and min(distance_to_polyline(x, y, c) for c in geometry.curb_lines) <= curb_m:
            return "at the curb"
        return "on the sidewalk"
    if any(point_in_polygon(x, y, p) for p in geometry.road_polys):
        return "in the roadway"
    return "on the sidewalk"  # verge beyond the sidewalk: off the road, the nearest class is the sidewalk


# ---- building blocks ------------------------------------------------------------------------------------------

def _building_blocks(occupied: list[Polygon], bounds: tuple[float, float, float, float],
                     centre: tuple[float, float]) -> list[Building]:
    """Grid of blocks in each quadrant around ``centre`` that keep ``BUILDING_SETBACK_M`` from roads/sidewalks."""
    xmin, ymin, xmax, ymax = bounds
    res = 1.0
    w = int(math.ceil((xmax - xmin) / res)) + 1
    h = int(math.ceil((ymax - ymin) / res)) + 1
    grid = np.zeros((h, w), np.uint8)
    for poly in occupied:
        pix = np.round((poly - [xmin, ymin]) / res).astype(np.int32)
        cv2.fillPoly(grid, [pix.reshape(-1, 1, 2)], 1)
    k = int(2 * BUILDING_SETBACK_M / res) + 1
    grid = cv2.dilate(grid, np.ones((k, k), np.uint8))

    def free(x0: float, y0: float, x1: float, y1: float) -> bool:
        c0, c1 = sorted((int((x0 - xmin) / res), int((x1 - xmin) / res)))
        r0, r1 = sorted((int((y0 - ymin) / res), int((y1 - ymin) / res)))
        c0, r0 = max(c0, 0), max(r0, 0)
        c1, r1 = min(c1, w - 1), min(r1, h - 1)
        if c1 <= c0 or r1 <= r0:
            return False
        return not grid[r0:r1 + 1, c0:c1 + 1].any()

    rng = np.random.default_rng(7)  # fixed: the same town every time
    out: list[Building] = []
    cx, cy = centre
    for sx in (-1, 1):
        for sy in (-1, 1):
            lim_x = (xmax - cx) if sx > 0 else (cx - xmin)
            lim_y = (ymax - cy) if sy > 0 else (cy - ymin)
            # the nearest corner of free space along the diagonal, then pulled toward each road separately
            t = next((t for t in np.arange(0.0, min(lim_x, lim_y), 1.0)
                      if free(cx + sx * t, cy + sy * t, cx + sx * (t + 8), cy + sy * (t + 8))), None)
            if t is None:
                continue
            a = b = float(t)
            while a > 0 and free(cx + sx * (a - 1), cy + sy * b, cx + sx * (a + 8), cy + sy * (b + 8)):
                a -= 1
            while b > 0 and free(cx + sx * a, cy + sy * (b - 1), cx + sx * (a + 8), cy + sy * (b + 8)):
                b -= 1
            i0 = a
            while i0 + 8 <= lim_x:
                i1 = min(i0 + BLOCK_M, lim_x)
                j0 = b
                while j0 + 8 <= lim_y:
                    j1 = min(j0 + BLOCK_M, lim_y)
                    # only the blocks lining a road: the ones behind them are never seen from a street
                    front_row = i0 == a or j0 == b
                    if front_row and free(cx + sx * i0, cy + sy * j0, cx + sx * i1, cy + sy * j1):
                        xs = sorted((cx + sx * i0, cx + sx * i1))
                        ys = sorted((cy + sy * j0, cy + sy * j1))
                        fp = np.array([[xs[0], ys[0]], [xs[1], ys[0]], [xs[1], ys[1]], [xs[0], ys[1]]])
                        colour = palette.BUILDING_WALLS[int(rng.integers(len(palette.BUILDING_WALLS)))]
                        out.append(Building(fp, float(rng.uniform(8.0, 24.0)), colour))
                    j0 = j1 + ALLEY_M
                i0 = i1 + ALLEY_M
    return out


# ---- loading --------------------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=8)
def _load_cached(path_str: str, mtime: float) -> SceneGeometry:
    import sumolib  # deferred: sumolib is only needed when a network is actually read

    try:
        net = sumolib.net.readNet(path_str, withInternal=True, withPedestrianConnections=True)
    except Exception as exc:  # sumolib raises assorted XML / attribute errors
        raise InputError(f"{path_str}: not a readable SUMO network ({exc.__class__.__name__}: {exc})") from None

    lanes_road: list[Polygon] = []
    sidewalks: list[Polygon] = []
    walking: list[Polygon] = []
    crossings: list[Polygon] = []
    stripes: list[Polygon] = []
    dividers: list[Polygon] = []
    centre_lines: list[Polygon] = []
    curbs: list[Polygon] = []
    curb_lines: list[Polygon] = []
    junctions: list[Polygon] = []

    edge_pairs = {(e.getFromNode().getID(), e.getToNode().getID()) for e in net.getEdges(withInternal=False)}
    for edge in net.getEdges(withInternal=True):
        func = edge.getFunction()
        for lane in edge.getLanes():
            shape = np.asarray(lane.getShape(), dtype=np.float64)
            if len(shape) < 2:
                continue
            width = float(lane.getWidth())
            if func == "walkingarea":
                if len(shape) >= 3:
                    walking.append(shape)
            elif func == "crossing":
                crossings.append(strip_polygon(shape, width / 2.0, -width / 2.0))
                stripes.extend(zebra_stripes(shape, width))
            elif func == "internal":
                if lane.allows("passenger"):
                    lanes_road.append(strip_polygon(shape, width / 2.0, -width / 2.0))
            else:
                poly = strip_polygon(shape, width / 2.0, -width / 2.0)
                if lane.allows("passenger") or not lane.allows("pedestrian"):
                    lanes_road.append(poly)
                else:
                    sidewalks.append(poly)
        if func:
            continue
        drive = [ln for ln in edge.getLanes() if not (ln.allows("pedestrian") and not ln.allows("passenger"))]
        drive.sort(key=lambda ln: ln.getIndex())
        if not drive:
            continue
        has_sidewalk = any(ln.allows("pedestrian") and not ln.allows("passenger") for ln in edge.getLanes())
        for lo in drive[:-1]:
            border = offset_polyline(np.asarray(lo.getShape(), float), lo.getWidth() / 2.0)
            for d in dashes(border, DASH_M, GAP_M):
                dividers.append(strip_polygon(d, MARK_WIDTH_M / 2, -MARK_WIDTH_M / 2))
        top = drive[-1]
        left = offset_polyline(np.asarray(top.getShape(), float), top.getWidth() / 2.0)
        opposite = (edge.getToNode().getID(), edge.getFromNode().getID()) in edge_pairs
        if opposite:
            # both directions draw their own half of a double line, which meets at the shared border
            centre_lines.append(strip_polygon(left, 0.0, -MARK_WIDTH_M))
        else:
            dividers.append(strip_polygon(left, MARK_WIDTH_M / 2, -MARK_WIDTH_M / 2))
        bottom = drive[0]
        edge_line = offset_polyline(np.asarray(bottom.getShape(), float), -bottom.getWidth() / 2.0)
        if has_sidewalk:
            curbs.append(strip_polygon(edge_line, 0.0, -CURB_WIDTH_M))
            curb_lines.append(edge_line)

    for node in net.getNodes():
        shape = np.asarray(node.getShape(), dtype=np.float64)
        if len(shape) >= 3:
            junctions.append(shape)

    xmin, ymin, xmax, ymax = net.getBoundary()
    pad = 20.0
    bounds = (xmin - pad, ymin - pad, xmax + pad, ymax + pad)
    main = max(net.getNodes(), key=lambda n: len(n.getIncoming()) + len(n.getOutgoing()))
    centre = tuple(float(c) for c in main.getCoord()[:2])

    geo = SceneGeometry(source=path_str, bounds=bounds, centre=centre)  # type: ignore[arg-type]
    x0, y0, x1, y1 = bounds
    verge = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    geo.layers = [
        ("verge", palette.TERRAIN, [verge]),
        ("sidewalk", palette.SIDEWALK, sidewalks),
        ("walkingarea", palette.WALKING_AREA, walking),
        ("junction", palette.JUNCTION, junctions),
        ("lane", palette.ASPHALT, lanes_road),
        ("crossing", palette.JUNCTION, crossings),
        ("curb", palette.CURB, curbs),
        ("divider", palette.LANE_MARK, dividers),
        ("centre_line", palette.CENTRE_LINE, centre_lines),
        ("zebra", palette.ZEBRA, stripes),
    ]
    geo.road_polys = lanes_road + junctions
    geo.sidewalk_polys = sidewalks + walking
    geo.crossing_polys = crossings
    geo.curb_lines = curb_lines
    geo.buildings = _building_blocks(lanes_road + sidewalks + walking + junctions + crossings, bounds, centre)
    return geo


def load_geometry(net_file: Path | str) -> SceneGeometry:
    """The static geometry of a SUMO network, cached per path (and modification time)."""
    path = Path(net_file)
    if not path.is_file():
        raise InputError(f"{path}: network file not found")
    return _load_cached(str(path.resolve()), path.stat().st_mtime)
