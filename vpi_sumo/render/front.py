"""The front-camera view: the scene through the ego's pinhole camera (painter's algorithm, OpenCV).

Order: sky and ground fill split at the horizon (zero pitch puts it at the image centre row), then the flat
ground layers of the network in their fixed order, then every upright thing (building faces, vehicle boxes,
pedestrian figures) sorted far to near. Polygons are clipped against the near plane and a widened frustum in
camera space before projection, so things behind or beside the camera never wrap around.
"""

from __future__ import annotations

import functools
import math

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


# ---- clipping (pure) ------------------------------------------------------------------------------------------

def clip_polygon(poly: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """Sutherland-Hodgman against the half-space ``normal . p >= offset`` (camera-space polygon, (N, 3))."""
    if len(poly) == 0:
        return poly
    d = poly @ normal - offset
    inside = d >= 0
    if inside.all():
        return poly
    if not inside.any():
        return poly[:0]
    out = []
    n = len(poly)
    for i in range(n):
        j = (i + 1) % n
        a, b = poly[i], poly[j]
        da, db = d[i], d[j]
        if da >= 0:
            out.append(a)
        if (da >= 0) != (db >= 0):
            t = da / (da - db)
            out.append(a + (b - a) * t)
    return np.array(out) if out else poly[:0]


def _clip_planes(cam: PinholeCamera) -> list[tuple[np.ndarray, float]]:
    k = (cam.width / 2.0) / cam.f * SIDE_MARGIN
    return [
        (np.array([0.0, 0.0, 1.0]), NEAR_M),
        (np.array([-1.0, 0.0, k]), 0.0),  # x <= k z
        (np.array([1.0, 0.0, k]), 0.0),  # -x <= k z
    ]


def clip_to_frustum(cam_poly: np.ndarray, cam: PinholeCamera) -> np.ndarray:
    for normal, off in _clip_planes(cam):
        cam_poly = clip_polygon(cam_poly, normal, off)
        if len(cam_poly) < 3:
            return cam_poly[:0]
    return cam_poly


# ---- ground ---------------------------------------------------------------------------------------------------

def _ground_cache(geometry: SceneGeometry) -> list[tuple[palette.Colour, np.ndarray, np.ndarray]]:
    """Per layer: colour, all vertices stacked (M, 3) with z = 0, and polygon start offsets."""
    cache = getattr(geometry, "_front_ground", None)
    if cache is None:
        cache = []
        for name, colour, polys in geometry.layers:
            if name == "verge" or not polys:
                continue
            verts = np.vstack([np.column_stack([p, np.zeros(len(p))]) for p in polys])
            starts = np.cumsum([0] + [len(p) for p in polys])
            cache.append((colour, verts, starts))
        geometry._front_ground = cache  # type: ignore[attr-defined]
    return cache


def _draw_ground(img: np.ndarray, geometry: SceneGeometry, cam: PinholeCamera) -> None:
    k = (cam.width / 2.0) / cam.f * SIDE_MARGIN
    for colour, verts, starts in _ground_cache(geometry):
        cc = cam.to_camera(verts)
        z = cc[:, 2]
        x = cc[:, 0]
        s0 = starts[:-1]
        zmin = np.minimum.reduceat(z, s0)
        zmax = np.maximum.reduceat(z, s0)
        out_r = np.minimum.reduceat((x > k * z).astype(np.int8), s0) > 0
        out_l = np.minimum.reduceat((-x > k * z).astype(np.int8), s0) > 0
        inside = np.minimum.reduceat((np.abs(x) <= k * z).astype(np.int8), s0) > 0
        keep = (zmax >= NEAR_M) & (zmin <= MAX_RANGE_M) & ~out_r & ~out_l
        idx = np.nonzero(keep)[0]
        if len(idx) == 0:
            continue
        pix_all = np.full((len(cc), 2), 0.0)
        front = z > 1e-6
        pix_all[front] = cam.project_camera(cc[front])
        polys = []
        for i in idx:
            s, e = starts[i], starts[i + 1]
            if zmin[i] >= NEAR_M and inside[i]:
                pix = pix_all[s:e]
            else:
                poly = clip_to_frustum(cc[s:e], cam)
                if len(poly) < 3:
                    continue
                pix = cam.project_camera(poly)
            polys.append(np.round(pix * 4).astype(np.int32).reshape(-1, 1, 2))
        if polys:
            cv2.fillPoly(img, polys, colour, cv2.LINE_8, shift=2)


# ---- upright things -------------------------------------------------------------------------------------------

def _fill_face(img: np.ndarray, cam: PinholeCamera, quad_world: np.ndarray, colour: palette.Colour) -> None:
    cc = clip_to_frustum(cam.to_camera(quad_world), cam)
    if len(cc) < 3:
        return
    pix = cam.project_camera(cc)
    cv2.fillPoly(img, [np.round(pix * 4).astype(np.int32).reshape(-1, 1, 2)], colour, cv2.LINE_8, shift=2)


def _facing(quad: np.ndarray, outward: np.ndarray, cam_pos: np.ndarray) -> bool:
    return float(np.dot(outward, cam_pos - quad.mean(axis=0))) > 0


def _building_cache(geometry: SceneGeometry) -> dict[str, np.ndarray]:
    """All building faces and their windows as flat arrays, built once per geometry."""
    cache = getattr(geometry, "_front_buildings", None)
    if cache is not None:
        return cache
    quads, outward, colours, heights, win, win_start = [], [], [], [], [], [0]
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
            heights.append(b.height)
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
    cache = {
        "quads": np.array(quads, float).reshape(-1, 4, 3),
        "outward": np.array(outward, float).reshape(-1, 3),
        "colours": colours,
        "windows": np.array(win, float).reshape(-1, 4, 3),
        "win_start": np.array(win_start),
    }
    geometry._front_buildings = cache  # type: ignore[attr-defined]
    return cache


def _building_items(geometry: SceneGeometry, cam: PinholeCamera, cam_pos: np.ndarray) -> list[tuple]:
    """Camera-facing building faces inside the frustum, keyed by their farthest ground corner."""
    bc = _building_cache(geometry)
    quads = bc["quads"]
    if len(quads) == 0:
        return []
    centres = quads.mean(axis=1)
    facing = np.einsum("ij,ij->i", bc["outward"], cam_pos - centres) > 0
    cc = cam.to_camera(quads.reshape(-1, 3)).reshape(-1, 4, 3)
    k = (cam.width / 2.0) / cam.f * SIDE_MARGIN
    z = cc[:, :, 2]
    x = cc[:, :, 0]
    in_view = (z.max(axis=1) > NEAR_M) & ~(x > k * z).all(axis=1) & ~(-x > k * z).all(axis=1)
    dist = np.hypot(quads[:, :2, 0] - cam.x, quads[:, :2, 1] - cam.y).max(axis=1)
    keep = np.nonzero(facing & in_view & (dist < MAX_RANGE_M))[0]
    keep = keep[np.argsort(dist[keep])]  # near to far
    # key: the face's farthest ground point, so that anything standing in front of a long wall is painted
    # after it, and anything behind a corner is painted before it
    return [(float(dist[i]), "building", (int(i), cc[i])) for i in _unhidden(keep, cc, cam)]


def _unhidden(order: np.ndarray, cc: np.ndarray, cam: PinholeCamera) -> list[int]:
    """Drop wall faces that a nearer wall face (painted later) covers completely.

    With zero pitch and roll a vertical wall projects to a quadrilateral with vertical sides, bounded above and
    below by straight lines; face F is covered by a face N painted after it when N spans F's columns and its
    top and bottom lines enclose F's at both of F's side columns (the lines are linear in u)."""
    spans: list[tuple[float, float, float, float, float, float]] = []  # u0, u1, top0, top1, bot0, bot1 at u0/u1
    out: list[int] = []
    for i in order:
        q = cc[i]
        if (q[:, 2] <= NEAR_M).any():
            out.append(int(i))
            continue
        pix = cam.project_camera(q)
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
            out.append(int(i))
            spans.append((ua, ub, va_t, vb_t, va_b, vb_b))
    return out


def _draw_building(img: np.ndarray, geometry: SceneGeometry, cam: PinholeCamera, face: int,
                   face_cam: np.ndarray) -> None:
    bc = _building_cache(geometry)
    colour = bc["colours"][face]
    poly = face_cam
    if (poly[:, 2] < NEAR_M).any() or (np.abs(poly[:, 0]) > poly[:, 2] * (cam.width / 2.0) / cam.f).any():
        poly = clip_to_frustum(poly, cam)
        if len(poly) < 3:
            return
    pix = cam.project_camera(poly)
    cv2.fillPoly(img, [np.round(pix * 4).astype(np.int32).reshape(-1, 1, 2)], colour, cv2.LINE_8, shift=2)
    s, e = bc["win_start"][face], bc["win_start"][face + 1]
    if e <= s or cam.f * 1.6 / max(float(face_cam[:, 2].min()), NEAR_M) < 2.0:
        return  # no windows, or even the nearest would be under 2 px tall: the wall reads as a wall
    wc = cam.to_camera(bc["windows"][s:e].reshape(-1, 3)).reshape(-1, 4, 3)
    ok = (wc[:, :, 2] > NEAR_M).all(axis=1)
    if not ok.any():
        return
    wc = wc[ok]
    wp = cam.project_camera(wc.reshape(-1, 3)).reshape(-1, 4, 2)
    on = (np.abs(wp[:, :, 0] - cam.cx) < 4 * cam.width).all(axis=1) & (
        np.abs(wp[:, :, 1] - cam.cy) < 4 * cam.image_height).all(axis=1)
    if on.any():
        cv2.fillPoly(img, list(np.round(wp[on] * 4).astype(np.int32).reshape(-1, 4, 1, 2)), palette.WINDOW,
                     cv2.LINE_8, shift=2)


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


def _draw_vehicle(img: np.ndarray, cam: PinholeCamera, v: VehicleView, cam_pos: np.ndarray) -> None:
    corners = vehicle_boxes(v)
    body = palette.vehicle_colour(v.color)
    centre = corners.mean(axis=0)
    h = v.height
    # bands up each side: tyres/shadow, body, glass, roof edge
    bands = ((0.0, 0.32, palette.TYRE, 1.0), (0.32, 0.58 * h, body, 1.0), (0.58 * h, 0.93 * h, palette.GLASS, 1.0),
             (0.93 * h, h, body, 1.0))
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        mid = (a + b) / 2.0
        outward = np.array([mid[0] - centre[0], mid[1] - centre[1], 0.0])
        side = np.array([a, b, b + [0, 0, h], a + [0, 0, h]])
        if not _facing(side, outward, cam_pos):
            continue
        light = 0.7 + 0.3 * abs(float(np.dot(outward[:2], cam.forward))) / max(np.linalg.norm(outward), 1e-9)
        for z0, z1, colour, _ in bands:
            quad = np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1]])
            _fill_face(img, cam, quad, colour if colour is palette.TYRE else palette.shade(colour, light))
    if cam.height > h:
        _fill_face(img, cam, corners[4:], palette.shade(body, 1.1))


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
    items = _building_items(geometry, cam, cam_pos)
    for v in snapshot.vehicles:
        if v.id == snapshot.ego.id:
            continue
        cx, cy = v.centre()
        items.append((math.hypot(cx - cam.x, cy - cam.y), "vehicle", v))
    for p in snapshot.pedestrians:
        items.append((math.hypot(p.x - cam.x, p.y - cam.y), "ped", p))
    for _, kind, payload in sorted(items, key=lambda it: -it[0]):
        if kind == "building":
            face, face_cam = payload
            _draw_building(img, geometry, cam, face, face_cam)
        elif kind == "vehicle":
            _draw_vehicle(img, cam, payload, cam_pos)
        else:
            draw_pedestrian(img, cam, payload)
    return img
