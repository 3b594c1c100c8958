"""The front-camera view: the scene through the ego's pinhole camera (painter's algorithm, OpenCV).

Order: sky and ground fill split at the horizon (zero pitch puts it at the image centre row), then the flat
ground layers of the network in their fixed order, then every upright thing (building faces, vehicle boxes,
pedestrian figures) sorted far to near. Polygons are clipped against the near plane and a widened frustum in
camera space before projection, so things behind or beside the camera never wrap around.

Speed (a frame is rendered at every trigger and animation step): the static scenery is reduced once per network
to stacked arrays (``_ground_cache``, ``_building_cache``), and each frame transforms, culls and projects all of
it with a few vectorised numpy calls; equal ground polygons go to fillPoly as one (n, m, 2) block. The polygons
that cross a clipping plane are clipped together, one plane at a time over all of them (``_clip_project_many``).
Every pixel coordinate is computed by the same floating-point operations, in the same order, as the
one-polygon-at-a-time renderer this replaced: elementwise numpy arithmetic and Python float arithmetic round
alike, reductions keep their shapes, and the side planes' distances stay ``@ normal`` (whose rows do not depend
on the batch they are computed in, for two rows or more; a single row is computed differently). What is left
out of a fillPoly call paints no pixel: windows wholly beyond the image border. The frames are frozen byte for
byte by ``tests/render/test_frame_identity.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from vpi_sumo.errors import InputError
from vpi_sumo.records import SceneSnapshot, VehicleView, heading_to_unit
from vpi_sumo.render import palette
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.figure import draw_pedestrian
from vpi_sumo.render.geometry import SceneGeometry

NEAR_M = 0.3
SIDE_MARGIN = 1.15  # clip planes a little outside the 120 deg frustum
MAX_RANGE_M = 260.0
OFFSCREEN_PX = 2.0  # a window whose corners all lie this far beyond one image border paints no pixel


# ---- clipping (pure) ------------------------------------------------------------------------------------------

def _sutherland_hodgman(pts: list[list[float]], dist: list[float]) -> list[list[float]]:
    """The part of a polygon (vertex list) where the signed plane distance ``dist`` is >= 0."""
    out = []
    n = len(pts)
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        a, b = pts[i], pts[j]
        da, db = dist[i], dist[j]
        if da >= 0:
            out.append(a)
        if (da >= 0) != (db >= 0):
            t = da / (da - db)
            out.append([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t])
    return out


def clip_polygon(poly: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """Sutherland-Hodgman against the half-space ``normal . p >= offset`` (camera-space polygon, (N, 3))."""
    if len(poly) == 0:
        return poly
    dist = (poly @ normal - offset).tolist()
    if min(dist) >= 0:
        return poly
    if max(dist) < 0:
        return poly[:0]
    return np.array(_sutherland_hodgman(poly.tolist(), dist))


Planes = tuple[tuple[np.ndarray, float], ...]


@functools.lru_cache(maxsize=8)
def _frustum(width: int, f: float) -> tuple[float, Planes]:
    """Side-plane slope k and the three clip planes: near, ``x <= k z``, ``-x <= k z``."""
    k = (width / 2.0) / f * SIDE_MARGIN
    planes = ((np.array([0.0, 0.0, 1.0]), NEAR_M), (np.array([-1.0, 0.0, k]), 0.0), (np.array([1.0, 0.0, k]), 0.0))
    for normal, _ in planes:
        normal.setflags(write=False)
    return k, planes


def clip_to_frustum(cam_poly: np.ndarray, cam: PinholeCamera) -> np.ndarray:
    """The plain clipper: near plane, then the two side planes, in turn (``_clip_project_many`` must agree)."""
    for normal, offset in _frustum(cam.width, cam.f)[1]:
        cam_poly = clip_polygon(cam_poly, normal, offset)
        if len(cam_poly) < 3:
            return cam_poly[:0]
    return cam_poly


def _clip_batch(v: np.ndarray, counts: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``_sutherland_hodgman`` of many polygons against one plane at once: vertices ``v`` (M, 3) polygon after
    polygon, ``counts`` (P,) all >= 1, signed distances ``dist`` (M,). Every output vertex comes from the same
    elementwise operations, in the same order, as the vertex-list clipper's; a polygon wholly inside comes out
    as it went in. Returns the vertices and the new counts (0 for a polygon wholly outside)."""
    ends = np.cumsum(counts)
    starts = ends - counts
    nxt = np.arange(1, len(v) + 1)
    nxt[ends - 1] = starts
    inside = dist >= 0
    cross = inside != inside[nxt]
    emit = inside.astype(np.intp) + cross
    pos = np.cumsum(emit) - emit
    out = np.empty((int(pos[-1] + emit[-1]), 3))
    out[pos[inside]] = v[inside]
    i = np.flatnonzero(cross)
    j = nxt[i]
    da, db = dist[i], dist[j]
    a = v[i]
    out[pos[i] + inside[i]] = a + (v[j] - a) * (da / (da - db))[:, None]
    return out, np.add.reduceat(emit, starts)


def _clip_project_many(polys: list[np.ndarray], cam: PinholeCamera) -> list[np.ndarray | None]:
    """``clip_to_frustum`` then ``_pixels`` of every polygon (camera frame, (n, 3) each), all at once; None where
    less than a triangle is left.

    A plane that leaves a polygon unchanged may be applied to it all the same (Sutherland-Hodgman keeps such a
    polygon vertex for vertex), so each plane is applied to every polygon left: the near plane with the exact
    distance ``z - NEAR_M``, the side planes with ``@ normal - offset`` over all the polygons' vertices at once,
    whose rows equal the per-polygon product's (the polygons have 3 or more vertices; only a single-row product
    is computed differently)."""
    out: list[np.ndarray | None] = [None] * len(polys)
    ids = np.array([i for i, p in enumerate(polys) if len(p) >= 3], np.intp)
    if not len(ids):
        return out
    v = np.concatenate([polys[i] for i in ids.tolist()]).astype(np.float64, copy=False)
    counts = np.array([len(polys[i]) for i in ids.tolist()], np.intp)
    planes = _frustum(cam.width, cam.f)[1]
    for plane, (normal, offset) in enumerate(planes):
        dist = v[:, 2] - NEAR_M if plane == 0 else v @ normal - offset
        if dist.min() >= 0:
            continue  # every vertex inside: the plane keeps every polygon as it is
        v, counts = _clip_batch(v, counts, dist)
        keep = counts >= 3
        if not keep.all():
            v = v[np.repeat(keep, counts)]
            counts, ids = counts[keep], ids[keep]
            if not len(ids):
                return out
    f, cx, cy = cam.f, cam.cx, cam.cy  # _pixels' arithmetic
    inv = f / v[:, 2]
    pix = np.empty((len(v), 2), np.int32)
    pix[:, 0] = np.round((cx + v[:, 0] * inv) * 4)
    pix[:, 1] = np.round((cy + v[:, 1] * inv) * 4)
    start = 0
    for i, n in zip(ids.tolist(), counts.tolist(), strict=True):
        out[i] = pix[start:start + n]
        start += n
    return out


def _pixels(cam: PinholeCamera, cam_pts: np.ndarray) -> np.ndarray:
    """Camera-frame points -> int32 pixel coordinates in quarter pixels (``cv2.fillPoly(..., shift=2)``)."""
    return np.round(cam.project_camera(cam_pts) * 4).astype(np.int32)


def _fill(img: np.ndarray, polys: list[np.ndarray], colour: palette.Colour) -> None:
    cv2.fillPoly(img, polys, colour, cv2.LINE_8, shift=2)


# ---- ground ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Layer:
    """One ground layer: its colour, its polygons' index range, and their common vertex count (0 if mixed)."""

    colour: palette.Colour
    first: int
    end: int
    n_vertices: int


@dataclass(frozen=True)
class _Ground:
    """All drawn ground polygons stacked: vertices (M, 3) with z = 0, polygon start offsets (P + 1), and the
    layers in painter's order."""

    verts: np.ndarray
    starts: np.ndarray
    layers: tuple[_Layer, ...]


def _ground_cache(geometry: SceneGeometry) -> _Ground:
    cache = getattr(geometry, "_front_ground", None)
    if cache is None:
        polys: list[np.ndarray] = []
        layers = []
        for name, colour, layer_polys in geometry.layers:
            if name == "verge" or not layer_polys:
                continue
            sizes = {len(p) for p in layer_polys}
            layers.append(_Layer(colour, len(polys), len(polys) + len(layer_polys),
                                 sizes.pop() if len(sizes) == 1 else 0))
            polys += layer_polys
        verts = np.vstack([np.column_stack([p, np.zeros(len(p))]) for p in polys]) if polys else np.zeros((0, 3))
        cache = _Ground(verts, np.cumsum([0] + [len(p) for p in polys]), tuple(layers))
        geometry._front_ground = cache  # type: ignore[attr-defined]
    return cache


def _draw_ground(img: np.ndarray, geometry: SceneGeometry, cam: PinholeCamera) -> None:
    """Each layer in one fillPoly call (as always: overlapping polygons of one layer fill even-odd; the order of
    the polygons within the call does not matter)."""
    g = _ground_cache(geometry)
    if not g.layers:
        return
    k = _frustum(cam.width, cam.f)[0]
    cc = cam.to_camera(g.verts)
    z = cc[:, 2]
    x = cc[:, 0]
    s0 = g.starts[:-1]
    kz = k * z
    zmin = np.minimum.reduceat(z, s0)
    zmax = np.maximum.reduceat(z, s0)
    out_r = np.minimum.reduceat((x > kz).astype(np.int8), s0) > 0
    out_l = np.minimum.reduceat((-x > kz).astype(np.int8), s0) > 0
    inside = np.minimum.reduceat((np.abs(x) <= kz).astype(np.int8), s0) > 0
    keep = (zmax >= NEAR_M) & (zmin <= MAX_RANGE_M) & ~out_r & ~out_l
    direct = keep & (zmin >= NEAR_M) & inside  # wholly inside the frustum: projected as they are
    to_clip = keep & ~direct
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        pix = _pixels(cam, cc)  # every vertex; only those of `direct` polygons are used
    starts = g.starts.tolist()
    crossing = np.flatnonzero(to_clip).tolist()  # all layers' polygons that cross a plane, clipped at once
    clipped_all = dict(zip(crossing, _clip_project_many([cc[starts[i]:starts[i + 1]] for i in crossing], cam),
                           strict=True))
    for layer in g.layers:
        p0, p1 = layer.first, layer.end
        polys: list[np.ndarray] | np.ndarray
        if layer.n_vertices:  # one block of equal polygons: select the direct ones at once
            block = pix[starts[p0]:starts[p1]].reshape(p1 - p0, layer.n_vertices, 2)
            polys = block[direct[p0:p1]]
        else:
            polys = [pix[starts[i]:starts[i + 1]] for i in (np.flatnonzero(direct[p0:p1]) + p0).tolist()]
        clipped = [c for i in (np.flatnonzero(to_clip[p0:p1]) + p0).tolist() if (c := clipped_all[i]) is not None]
        if clipped:
            polys = [*polys, *clipped]
        if len(polys):
            _fill(img, polys, layer.colour)  # type: ignore[arg-type]


# ---- buildings ------------------------------------------------------------------------------------------------

def _building_cache(geometry: SceneGeometry) -> dict[str, np.ndarray]:
    """All building faces and their windows as flat arrays, built once per geometry."""
    cache = getattr(geometry, "_front_buildings", None)
    if cache is not None:
        return cache
    quads, outward, colours, win, win_start = [], [], [], [], [0]
    for b in geometry.buildings:
        fp = b.footprint
        c = fp.mean(axis=0)
        for i in range(4):
            a, bb = fp[i], fp[(i + 1) % 4]
            quads.append([[a[0], a[1], 0.0], [bb[0], bb[1], 0.0], [bb[0], bb[1], b.height],
                          [a[0], a[1], b.height]])
            mid = (a + bb) / 2.0
            n = np.array([mid[0] - c[0], mid[1] - c[1], 0.0])
            n /= max(float(np.linalg.norm(n)), 1e-9)
            outward.append(n)
            colours.append(palette.shade(b.colour, 0.8 + 0.2 * abs(n[0])))
            # rows of windows make the walls read as buildings and give the eye a scale
            length = float(np.linalg.norm(bb - a))
            d = (bb - a) / max(length, 1e-9)
            n_cols = int(length // 4.0)
            for floor in range(int((b.height - 1.0) // 3.0)):
                z0 = 1.2 + 3.0 * floor
                for col in range(n_cols):
                    s0 = 1.0 + 4.0 * col + (length - 4.0 * n_cols) / 2.0
                    p0 = a + d * s0
                    p1 = a + d * (s0 + 1.8)
                    win.append([[p0[0], p0[1], z0], [p1[0], p1[1], z0], [p1[0], p1[1], z0 + 1.6],
                                [p0[0], p0[1], z0 + 1.6]])
            win_start.append(len(win))
    quads_arr = np.array(quads, float).reshape(-1, 4, 3)
    cache = {
        "quads": quads_arr,
        "centres": quads_arr.mean(axis=1),
        "outward": np.array(outward, float).reshape(-1, 3),
        "colours": colours,
        "windows": np.array(win, float).reshape(-1, 4, 3),
        "win_start": np.array(win_start),
        "win_face": np.repeat(np.arange(len(quads)), np.diff(win_start)),
    }
    geometry._front_buildings = cache  # type: ignore[attr-defined]
    return cache


def _visible_faces(geometry: SceneGeometry, cam: PinholeCamera, cam_pos: np.ndarray
                   ) -> tuple[list[int], np.ndarray, np.ndarray]:
    """Camera-facing building faces inside the frustum that no nearer face hides, near to far; with every
    face's camera-frame corners and its sort key, the farthest ground corner (so that anything standing in
    front of a long wall is painted after it, and anything behind a corner before it)."""
    bc = _building_cache(geometry)
    quads = bc["quads"]
    if len(quads) == 0:
        return [], np.zeros((0, 4, 3)), np.zeros(0)
    facing = np.einsum("ij,ij->i", bc["outward"], cam_pos - bc["centres"]) > 0
    cc = cam.to_camera(quads.reshape(-1, 3)).reshape(-1, 4, 3)
    k = (cam.width / 2.0) / cam.f * SIDE_MARGIN
    z = cc[:, :, 2]
    x = cc[:, :, 0]
    in_view = (z.max(axis=1) > NEAR_M) & ~(x > k * z).all(axis=1) & ~(-x > k * z).all(axis=1)
    dist = np.hypot(quads[:, :2, 0] - cam.x, quads[:, :2, 1] - cam.y).max(axis=1)
    keep = np.nonzero(facing & in_view & (dist < MAX_RANGE_M))[0]
    keep = keep[np.argsort(dist[keep])]  # near to far
    return _unhidden(keep, cc, cam), cc, dist


def _unhidden(order: np.ndarray, cc: np.ndarray, cam: PinholeCamera) -> list[int]:
    """Drop wall faces that a nearer wall face (painted later) covers completely.

    With zero pitch and roll a vertical wall projects to a quadrilateral with vertical sides, bounded above and
    below by straight lines; face F is covered by a face N painted after it when N spans F's columns and its
    top and bottom lines enclose F's at both of F's side columns (the lines are linear in u)."""
    faces = cc[order]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        projected = cam.project_camera(faces.reshape(-1, 3)).reshape(-1, 4, 2).tolist()
    straddles = (faces[:, :, 2] <= NEAR_M).any(axis=1).tolist()
    spans: list[tuple[float, float, float, float, float, float]] = []  # u0, u1, top0, top1, bot0, bot1 at u0/u1
    out: list[int] = []
    for i, pix, near in zip(order.tolist(), projected, straddles, strict=True):
        if near:
            out.append(i)
            continue
        (ua, va_b), (ub, vb_b), (_, vb_t), (_, va_t) = pix
        if ua > ub:
            ua, ub, va_b, vb_b, va_t, vb_t = ub, ua, vb_b, va_b, vb_t, va_t
        hidden = False
        for u0, u1, t0, t1, b0, b1 in spans:
            if u0 <= ua and ub <= u1:
                w = u1 - u0 if u1 > u0 else 1e-9
                top_a = t0 + (t1 - t0) * (ua - u0) / w
                top_b = t0 + (t1 - t0) * (ub - u0) / w
                bot_a = b0 + (b1 - b0) * (ua - u0) / w
                bot_b = b0 + (b1 - b0) * (ub - u0) / w
                if top_a <= va_t and top_b <= vb_t and bot_a >= va_b and bot_b >= vb_b:
                    hidden = True
                    break
        if not hidden:
            out.append(i)
            spans.append((ua, ub, va_t, vb_t, va_b, vb_b))
    return out


_NO_WINDOWS = np.zeros((0, 4, 2), np.int32)


@dataclass(frozen=True)
class _Wall:
    """One building face ready to paint: its polygon and its windows, in quarter pixels."""

    colour: palette.Colour
    outline: np.ndarray
    windows: np.ndarray  # (n, 4, 2)


def _walls(geometry: SceneGeometry, cam: PinholeCamera, faces: list[int], cc: np.ndarray) -> list[_Wall | None]:
    """The faces' outlines (clipped where they leave the image) and windows, all faces at once; None for a face
    that clipping removes."""
    if not faces:
        return []
    bc = _building_cache(geometry)
    fc = cc[faces]
    z = fc[:, :, 2]
    x = fc[:, :, 0]
    # faces leaving the image (not just the widened frustum) go through the clipper, as they always have
    to_clip = ((z < NEAR_M).any(axis=1) | (np.abs(x) > z * (cam.width / 2.0) / cam.f).any(axis=1)).tolist()
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        quarter = _pixels(cam, fc.reshape(-1, 3)).reshape(-1, 4, 2)
    crossing = [j for j, clip in enumerate(to_clip) if clip]
    outlines: list[np.ndarray | None] = list(quarter)
    for j, outline in zip(crossing, _clip_project_many([fc[j] for j in crossing], cam), strict=True):
        outlines[j] = outline
    # windows: skipped on faces where even the nearest would be under 2 px tall (the wall reads as a wall)
    tall = (cam.f * 1.6 / np.maximum(z.min(axis=1), NEAR_M) >= 2.0).tolist()
    windows = _window_pixels(cam, bc, [f for f, t in zip(faces, tall, strict=True) if t])
    return [None if o is None else _Wall(bc["colours"][f], o, windows.get(f, _NO_WINDOWS))
            for f, o in zip(faces, outlines, strict=True)]


def _window_pixels(cam: PinholeCamera, bc: dict[str, np.ndarray], faces: list[int]) -> dict[int, np.ndarray]:
    """Per face, its windows in front of the near plane that can touch the image, in quarter pixels, as one
    (n, 4, 2) array (fillPoly takes it as n polygons)."""
    wanted = np.zeros(len(bc["quads"]), bool)
    wanted[faces] = True
    sel = np.flatnonzero(wanted[bc["win_face"]])
    if not len(sel):
        return {}
    wc = cam.to_camera(bc["windows"][sel].reshape(-1, 3)).reshape(-1, 4, 3)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        wp = cam.project_camera(wc.reshape(-1, 3)).reshape(-1, 4, 2)
        u = wp[:, :, 0]
        v = wp[:, :, 1]
        on = ((wc[:, :, 2] > NEAR_M).all(axis=1) & (np.abs(u - cam.cx) < 4 * cam.width).all(axis=1)
              & (np.abs(v - cam.cy) < 4 * cam.image_height).all(axis=1))
        # windows wholly beyond one border change no pixel (and never overlap each other): left out
        off = ((u < -OFFSCREEN_PX).all(axis=1) | (u > cam.width + OFFSCREEN_PX).all(axis=1)
               | (v < -OFFSCREEN_PX).all(axis=1) | (v > cam.image_height + OFFSCREEN_PX).all(axis=1))
    draw = on & ~off
    pix = np.round(wp[draw] * 4).astype(np.int32)
    ends = np.cumsum(np.bincount(bc["win_face"][sel[draw]], minlength=len(wanted))).tolist()
    return {f: pix[ends[f - 1] if f else 0:ends[f]] for f in faces}


def _draw_wall(img: np.ndarray, wall: _Wall) -> None:
    _fill(img, [wall.outline], wall.colour)
    if len(wall.windows):
        _fill(img, wall.windows, palette.WINDOW)  # type: ignore[arg-type]


# ---- vehicles -------------------------------------------------------------------------------------------------

def _facing(quad: np.ndarray, outward: np.ndarray, cam_pos: np.ndarray) -> bool:
    return float(np.dot(outward, cam_pos - quad.mean(axis=0))) > 0


_vehicle_paint = functools.lru_cache(maxsize=256)(palette.vehicle_colour)


def vehicle_boxes(v: VehicleView) -> np.ndarray:
    """8 corners (world, z up) of a vehicle box; (x, y) is the front bumper."""
    ux, uy = heading_to_unit(v.heading_deg)
    lx, ly = -uy, ux
    cx, cy = v.centre()
    corners = []
    for z in (0.0, v.height):
        for fl, sl in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            corners.append([cx + ux * fl * v.length / 2 + lx * sl * v.width / 2,
                            cy + uy * fl * v.length / 2 + ly * sl * v.width / 2, z])
    return np.array(corners)


def _vehicle_faces(cam: PinholeCamera, v: VehicleView, cam_pos: np.ndarray
                   ) -> tuple[list[list[list[float]] | np.ndarray], list[palette.Colour]]:
    """World quads and colours of a vehicle's camera-facing sides, band by band, then the roof if seen."""
    corners = vehicle_boxes(v)
    body = _vehicle_paint(tuple(v.color))
    centre = corners.mean(axis=0)
    h = v.height
    # bands up each side: tyres/shadow, body, glass, roof edge
    bands = ((0.0, 0.32, palette.TYRE), (0.32, 0.58 * h, body), (0.58 * h, 0.93 * h, palette.GLASS),
             (0.93 * h, h, body))
    quads: list[list[list[float]] | np.ndarray] = []
    colours: list[palette.Colour] = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        mid = (a + b) / 2.0
        outward = np.array([mid[0] - centre[0], mid[1] - centre[1], 0.0])
        side = np.array([a, b, b + [0, 0, h], a + [0, 0, h]])
        if not _facing(side, outward, cam_pos):
            continue
        light = 0.7 + 0.3 * abs(float(np.dot(outward[:2], cam.forward))) / max(np.linalg.norm(outward), 1e-9)
        ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
        for z0, z1, colour in bands:
            quads.append([[ax, ay, z0], [bx, by, z0], [bx, by, z1], [ax, ay, z1]])
            colours.append(colour if colour is palette.TYRE else palette.shade(colour, light))
    if cam.height > h:
        quads.append(corners[4:])
        colours.append(palette.shade(body, 1.1))
    return quads, colours


def _draw_vehicle(img: np.ndarray, cam: PinholeCamera, v: VehicleView, cam_pos: np.ndarray) -> None:
    quads, colours = _vehicle_faces(cam, v, cam_pos)
    if not quads:
        return
    cc = cam.to_camera(np.array(quads, float).reshape(-1, 3)).reshape(-1, 4, 3)
    for outline, colour in zip(_clip_project_many(list(cc), cam), colours, strict=True):
        if outline is not None:
            _fill(img, [outline], colour)


# ---- the frame ------------------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=4)
def _background(height: int, width: int, horizon: int) -> np.ndarray:
    """Sky above the horizon row (zero pitch: the centre row), verge below."""
    img = np.empty((height, width, 3), np.uint8)
    img[:horizon] = palette.SKY
    img[horizon:] = palette.TERRAIN
    img[max(0, horizon - 2):horizon] = palette.HORIZON_HAZE
    img.setflags(write=False)
    return img


def render_front(geometry: SceneGeometry, snapshot: SceneSnapshot, camera: PinholeCamera | None = None
                 ) -> np.ndarray:
    """The ego's front-camera frame: BGR uint8, 720 x 1280 x 3 (paper Sec. 3.1 camera)."""
    cam = camera or PinholeCamera.from_ego(snapshot.ego)
    if cam.width <= 0 or cam.image_height <= 0:
        raise InputError(f"camera: bad image size {cam.width}x{cam.image_height}")
    img = _background(cam.image_height, cam.width, int(round(cam.cy))).copy()
    _draw_ground(img, geometry, cam)

    cam_pos = np.array([cam.x, cam.y, cam.height])
    faces, face_cc, dist = _visible_faces(geometry, cam, cam_pos)
    walls = _walls(geometry, cam, faces, face_cc)
    items: list[tuple[float, str, object]] = [
        (float(dist[f]), "building", wall) for f, wall in zip(faces, walls, strict=True)]
    for v in snapshot.vehicles:
        if v.id == snapshot.ego.id:
            continue
        cx, cy = v.centre()
        items.append((math.hypot(cx - cam.x, cy - cam.y), "vehicle", v))
    for p in snapshot.pedestrians:
        items.append((math.hypot(p.x - cam.x, p.y - cam.y), "ped", p))
    for _, kind, payload in sorted(items, key=lambda it: -it[0]):
        if kind == "building":
            if payload is not None:
                _draw_wall(img, payload)  # type: ignore[arg-type]
        elif kind == "vehicle":
            _draw_vehicle(img, cam, payload, cam_pos)  # type: ignore[arg-type]
        else:
            draw_pedestrian(img, cam, payload)  # type: ignore[arg-type]
    return img
