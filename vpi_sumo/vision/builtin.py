"""The offline built-in describer: reads only the pixels and the known camera model, never simulator state.

Pipeline for one frame (paper Sec. 3.2 asks the vision model for count, location, orientation, gaze, posture,
proximity, distractions and a Demographic line; this is a hand-built stand-in that a person can audit):

1. Segmentation: clothing is the only strongly saturated colour in the synthetic world (``render.palette``),
   so HSV saturation and value thresholds give the figure mask; connected components give the figures. A
   hair-and-skin blob with no clothing around it (a head above a parked car) is a figure too.
2. Parts by hue inside each figure: shirt, trousers, shoes, backpack (the back of the body), phone screen;
   head = the largest skin/hair blob above the torso.
3. Metric geometry from the pinhole model: the lowest shoe row is the ground contact, so the distance is
   ``z = f h / (v_c - c_y)`` and the height ``H = h (v_c - v_top) / (v_c - c_y)`` (h = camera height). When the
   feet are hidden (a parked car in front), the head's size gives a coarse distance instead.
4. Age group: silver hair -> Senior; otherwise height below 1.47 m -> Child, else Adult.
5. Cues: skin cap of the head (its share and offset give the gaze), backpack share and offset (body
   orientation), stride or foot step (walking), a sleeve above the head (raised hand), a lit screen (phone), ground
   colours sampled around the feet through the camera model (crosswalk / curb / sidewalk / roadway).
Distance and occlusion degrade all of this honestly: fewer pixels, no ground contact, no special cases.

Speed (the describer runs at every trigger): the only whole-frame work is the clothing mask (saturation and value
above thresholds, read from max and min channel through a table taken from OpenCV's own HSV conversion, so no
whole-frame HSV image is made; hue is converted only around each figure); dilation, labelling and closing run
only on the bounding rectangle of the pixels that are set, colour matches use OpenCV's inRange, and the ground
samples around the feet are read in one go. Each shortcut returns exactly what the plain code did
(``tests/render/test_frame_identity.py`` checks the colour matches and the clothing mask for all 2^24 colours and
freezes the descriptions).
"""

from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from vpi_sumo.description import format_description, location_phrase
from vpi_sumo.errors import InputError
from vpi_sumo.records import AgeGroup, Description, PedestrianObservation
from vpi_sumo.render import palette
from vpi_sumo.render.camera import HFOV_DEG, IMAGE_HEIGHT, IMAGE_WIDTH, MOUNT_HEIGHT_M, focal_length_px
from vpi_sumo.vision.base import VisionDescriber
from vpi_sumo.vision.images import check_image

HEAD_DIAMETER_M = 0.23  # nearly age-invariant (child ~0.21, adult ~0.24): the fallback ruler when feet are hidden


def _match(pix: np.ndarray, colour: palette.Colour, tol: int = 14) -> np.ndarray:
    """Pixels within ``tol`` of ``colour`` in every channel (bool)."""
    lo, hi = _colour_box(colour, tol)
    return cv2.inRange(pix, lo, hi) > 0


@functools.cache
def _saturated_min_diff() -> np.ndarray:
    """For each value V = max(B, G, R): the least max - min with OpenCV's 8-bit HSV saturation >=
    ``CLOTHING_MIN_SAT``, 255 (never met) where V < ``CLOTHING_MIN_VAL``. Read from ``cv2.cvtColor`` itself on
    every (V, max - min) pair, so the mask is OpenCV's to the rounding (saturation grows with max - min)."""
    v = np.repeat(np.arange(256), 256)
    d = np.minimum(np.tile(np.arange(256), 256), v)
    pairs = np.stack([v, v - d, v - d], -1).astype(np.uint8).reshape(256, 256, 3)
    sat = cv2.cvtColor(pairs, cv2.COLOR_BGR2HSV)[:, :, 1].reshape(-1)
    table = np.full(256, 255, np.uint8)
    for value in range(palette.CLOTHING_MIN_VAL, 256):
        ok = d[(v == value) & (sat >= palette.CLOTHING_MIN_SAT)]
        if len(ok):
            table[value] = ok.min()
    return table


class _Scratch(threading.local):
    """Whole-frame single-channel buffers, kept per thread and reused from frame to frame. A fresh frame-sized
    array can come from memory the allocator handed back to the system, and then costs a page fault per 4 KiB
    at first touch (about 3 ms per 1280 x 720 plane on a virtual machine); reused buffers cost none."""

    def planes(self, shape: tuple[int, int], n: int) -> list[np.ndarray]:
        have: list[np.ndarray] = getattr(self, "_planes", [])
        if len(have) < n or have[0].shape != shape:
            have = [np.empty(shape, np.uint8) for _ in range(n)]
            self._planes = have
        return have[:n]


_scratch = _Scratch()


def clothing_mask(img: np.ndarray) -> np.ndarray:
    """255 where a BGR pixel's HSV saturation >= ``CLOTHING_MIN_SAT`` and value >= ``CLOTHING_MIN_VAL``, else 0:
    ``cv2.inRange(cv2.cvtColor(img, BGR2HSV), (0, S, V), (180, 255, 255))`` without the whole-frame HSV image.
    The mask is written into this thread's scratch buffer: it is valid until the thread's next call."""
    b, g, r, hi, lo, least = _scratch.planes(img.shape[:2], 6)
    cv2.split(img, [b, g, r])
    cv2.max(cv2.max(b, g, dst=hi), r, dst=hi)
    cv2.min(cv2.min(b, g, dst=lo), r, dst=lo)
    cv2.subtract(hi, lo, dst=lo)  # max - min
    cv2.LUT(hi, _saturated_min_diff(), dst=least)
    return cv2.compare(lo, least, cv2.CMP_GE, dst=b)


def _colour_box(colour: palette.Colour, tol: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    return tuple(max(0, c - tol) for c in colour), tuple(min(255, c + tol) for c in colour)


@dataclass
class _Figure:
    x0: int
    y0: int
    x1: int  # exclusive
    y1: int


class BuiltinDescriber(VisionDescriber):
    """Pixels-only describer of the synthetic front camera (see the module docstring)."""

    name = "builtin"

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {
            "image_width": IMAGE_WIDTH,
            "image_height": IMAGE_HEIGHT,
            "hfov_deg": HFOV_DEG,
            "camera_height_m": MOUNT_HEIGHT_M,
            "min_pixels": 10,  # smallest clothing blob that counts as a figure
            "child_max_height_m": 1.47,  # between the child (<= 1.4) and the shortest adult / stooped senior
            "grey_hair_share": 0.3,
            "curb_m": 0.8,
            "crosswalk_near_m": 2.5,
            "walk_stride_ratio": 0.17,
            # share of pixels equal to their right-hand neighbour: the renderer's flat shading gives ~0.99, a
            # camera photo ~0.2; below it the describer refuses rather than guess
            "min_flat_share": 0.8,
        }

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__(config)
        c = config
        self.size = (int(c["image_width"]), int(c["image_height"]))
        self.f = focal_length_px(self.size[0], float(c["hfov_deg"]))
        self.cx = self.size[0] / 2.0
        self.cy = self.size[1] / 2.0
        self.h = float(c["camera_height_m"])

    # ---- public ---------------------------------------------------------------------------------------------
    def describe(self, image: np.ndarray) -> Description:
        t0 = time.perf_counter()
        img = check_image(image, "image", self.size)
        share = flat_share(img)
        if share < float(self.config["min_flat_share"]):
            raise InputError(f"image: not a flat-shaded frame of the project's renderer ({share:.0%} flat "
                             "pixels); the built-in describer reads synthetic frames only (use the openai "
                             "describer for real photos)")
        obs = self.observe(img)
        text = format_description(obs)
        conf = obs[0].confidence if obs else 0.5
        return Description(text=text, pedestrians=obs, demographic=obs[0].demographic if obs else None,
                           confidence=conf, source=self.name, latency_s=time.perf_counter() - t0)

    def observe(self, img: np.ndarray) -> list[PedestrianObservation]:
        sat_ok = clothing_mask(img)
        out = []
        for x, y, w, h in _dilated_blobs(sat_ok, 5):
            area = int(cv2.countNonZero(sat_ok[y:y + h, x:x + w]))
            if area < int(self.config["min_pixels"]) or h < 5:
                continue
            o = self._figure(img, sat_ok, _Figure(int(x), int(y), int(x + w), int(y + h)))
            if o is not None:
                out.append(o)
        out += self._heads_only(img, [o.bbox for o in out if o.bbox is not None])
        out.sort(key=lambda o: o.distance_m if o.distance_m is not None else 1e9)
        return out

    # ---- one figure -----------------------------------------------------------------------------------------
    def _figure(self, img: np.ndarray, sat_ok: np.ndarray, fig: _Figure
                ) -> PedestrianObservation | None:
        H, W = sat_ok.shape
        fh = fig.y1 - fig.y0
        fw = fig.x1 - fig.x0
        # search window: the head sits above the clothing, up to ~1/3 of the figure height
        ax0 = max(0, fig.x0 - fw // 2 - 2)
        ax1 = min(W, fig.x1 + fw // 2 + 2)
        ay0 = max(0, fig.y0 - fh // 2 - 2)
        ay1 = min(H, fig.y1 + 2)
        patch = img[ay0:ay1, ax0:ax1]
        hp = cv2.cvtColor(patch, cv2.COLOR_BGR2HSV)
        clothing = sat_ok[ay0:ay1, ax0:ax1] > 0
        hue = hp[:, :, 0].astype(np.int16)
        val = hp[:, :, 2].astype(np.int16)
        shoes = clothing & ((hue <= 8) | (hue >= 172))
        pants = clothing & (hue >= 100) & (hue <= 125)
        pack = clothing & (hue >= 9) & (hue <= 24)
        phone = clothing & (hue >= 80) & (hue <= 99) & (val >= 200)
        shirt = clothing & ~shoes & ~pants & ~pack & ~phone
        if not (shirt.any() or pants.any()):
            return None
        ys, xs = np.nonzero(clothing)
        cy0, cy1 = int(ys.min()), int(ys.max())

        # head: the largest skin/hair blob whose centre is in the upper part
        skin = _match(patch, palette.SKIN)
        hair_d = _match(patch, palette.HAIR_DARK)
        hair_g = _match(patch, palette.HAIR_GREY, 8)
        eyes = _match(patch, palette.EYES, 10)
        headish = (skin | hair_d | hair_g | eyes).astype(np.uint8)
        head = None
        nh, lab, hst, _ = cv2.connectedComponentsWithStats(headish, connectivity=8)
        shirt_rows = np.nonzero(shirt.any(axis=1))[0]
        torso_top = int(shirt_rows.min()) if len(shirt_rows) else cy0
        best = 0
        for j in range(1, nh):
            x, y, w, h, a = hst[j]
            centre_y = y + h / 2.0
            if centre_y > torso_top + 0.25 * (cy1 - torso_top) + 1 or a <= best:
                continue
            best = int(a)
            head = j
        head_mask = (lab == head) if head is not None else None

        # ground contact: the lowest shoe pixels; no visible shoes means the feet are hidden
        leg = shoes | pants
        legs_rows = np.nonzero(leg.any(axis=1))[0]
        shoe_rows = np.nonzero(shoes.any(axis=1))[0]
        bottom = int(legs_rows.max()) if len(legs_rows) else cy1
        feet_visible = len(shoe_rows) > 0 and int(shoe_rows.max()) >= bottom - 1
        v_c = ay0 + bottom + 0.5  # centre of the lowest covered row (OpenCV fills by pixel centre)
        below = ay0 + bottom + 1
        touches_edge = below >= H - 1
        occluded = (not feet_visible) or touches_edge
        if head_mask is not None:
            hy, hx = np.nonzero(head_mask)
            v_top = ay0 + float(hy.min())
            head_d = float(hy.max() - hy.min() + 1)
            head_cx = float(hx.mean())
            head_r = max(0.5 * float(max(hx.max() - hx.min() + 1, head_d)), 0.5)
        else:
            v_top = ay0 + float(torso_top)
            head_d = 0.0
            head_cx = head_r = 0.0

        if not occluded and v_c - self.cy > 0.5:
            z = self.f * self.h / (v_c - self.cy)
            height = self.h * (v_c - v_top) / (v_c - self.cy)
            if len(shoe_rows):
                sy, sx = np.nonzero(shoes)
                u_c = ax0 + float(sx[sy >= bottom - 2].mean()) + 0.5
            else:
                u_c = ax0 + float(xs.mean()) + 0.5
        elif head_d >= 2.0:
            # partly hidden from below: the head's larger extent is the least cut-off ruler
            z = self.f * HEAD_DIAMETER_M / max(head_d, 2.0 * head_r)
            height = self.h + (self.cy - v_top) * z / self.f
            u_c = ax0 + head_cx + 0.5
        else:
            return None  # neither feet nor a usable head: too little to say anything metric
        lateral = (u_c - self.cx) * z / self.f

        # age group
        demographic: AgeGroup
        hair_px = int((hair_d | hair_g)[head_mask].sum()) if head_mask is not None else 0
        grey_px = int(hair_g[head_mask].sum()) if head_mask is not None else 0
        if hair_px >= 2 and grey_px / hair_px >= float(self.config["grey_hair_share"]):
            demographic = "senior"
        elif height < float(self.config["child_max_height_m"]):
            demographic = "child"
        else:
            demographic = "adult"

        # the viewing basis at this pedestrian: e = toward the camera, r = image right (ground plane, camera axes)
        dx, dz = lateral, z
        norm = math.hypot(dx, dz)
        d = (dx / norm, dz / norm)
        e = (-d[0], -d[1])
        r = (d[1], -d[0])
        to_path = (-1.0 if lateral > 0 else 1.0, 0.0)

        # gaze from the skin cap of the head
        gaze = read_gaze(skin, eyes, head_mask, bool(phone.any()), lateral, z) if head_mask is not None else ""

        proximity = self._proximity(img, z, lateral, occluded)
        in_road = proximity.startswith(("on the crosswalk", "in the roadway"))

        # body orientation from the backpack (it is on the back)
        torso_rows = slice(torso_top, max(torso_top + 1, bottom - int(0.45 * (bottom - torso_top))))
        t_shirt = shirt[torso_rows]
        t_pack = pack[torso_rows]
        n_shirt = int(t_shirt.sum())
        n_pack = int(t_pack.sum())
        side_on = False
        if n_shirt + n_pack >= 3:
            ty, tx = np.nonzero(t_shirt | t_pack)
            half_w = max(1.0, (tx.max() - tx.min() + 1) / 2.0)
            share = n_pack / (n_shirt + n_pack)
            if n_pack:
                _, px_ = np.nonzero(t_pack)
                ox = (px_.mean() - tx.mean()) / half_w
            else:
                ox = 0.0
            s = min(max(float(-ox / 0.45), -1.0), 1.0)
            t = math.sqrt(max(0.0, 1 - s * s)) * (1.0 if share < 0.12 else -1.0)
            b = (s * r[0] + t * e[0], s * r[1] + t * e[1])
            orientation = orientation_class(b, to_path, in_road)
            side_on = abs(s) > 0.6
        else:
            orientation = "parallel to the roadway"
            side_on = False

        # posture: legs spread into an inverted V when walking (seen side-on), or one foot lands lower than the
        # other (seen head-on, the nearer foot is lower in the image); parallel legs read as standing
        fig_h_px = max(1.0, v_c - v_top)
        posture = "standing"  # legs hidden: no gait to see
        if len(legs_rows) >= 4 and feet_visible:
            pants_rows = np.nonzero(pants.any(axis=1))[0]
            top = int(pants_rows.min()) if len(pants_rows) else int(legs_rows.min())
            leg_h = bottom - top + 1
            band = max(1, int(round(0.1 * leg_h)))
            top_cols = np.nonzero(leg[top:top + band].any(axis=0))[0]
            low_band = max(1, int(round(0.25 * leg_h)))  # tall enough to hold a lifted swing foot
            low_cols = np.nonzero(leg[bottom - low_band + 1:bottom + 1].any(axis=0))[0]
            spread = 0.0
            if len(top_cols) and len(low_cols):
                spread = ((low_cols.max() - low_cols.min()) - (top_cols.max() - top_cols.min())) / fig_h_px
            cols = np.nonzero(leg.any(axis=0))[0]
            mid = (cols.min() + cols.max()) / 2.0
            lowest = (len(leg) - 1 - np.argmax(leg[::-1, cols], axis=0)).tolist()  # each column's lowest row
            left = [lw for c, lw in zip(cols, lowest, strict=True) if c < mid]
            right = [lw for c, lw in zip(cols, lowest, strict=True) if c > mid]
            step = abs(max(left) - max(right)) if left and right else 0
            # seen side-on, standing feet are apart in depth too, so the step only counts head-on
            stepped = not side_on and step >= max(2.0, 0.02 * fig_h_px)
            if spread >= float(self.config["walk_stride_ratio"]) or stepped:
                posture = "walking"

        # raised hand: sleeve or hand clearly above the top of the head
        raised = False
        if head_mask is not None:
            top_rows = np.nonzero((shirt | skin & ~head_mask).any(axis=1))[0]
            raised = len(top_rows) > 0 and (ay0 + top_rows.min()) < v_top - 0.35 * max(head_d, 2.0)
        conf = min(max(fig_h_px / 90.0, 0.15), 0.95) * (0.5 if occluded else 1.0)
        return PedestrianObservation(
            location=location_phrase(z, lateral),
            bbox=(int(ax0 + xs.min()), int(min(v_top, ay0 + cy0)), int(ax0 + xs.max() + 1), int(ay0 + bottom + 1)),
            distance_m=round(z, 2), lateral_m=round(lateral, 2), height_m=round(height, 2),
            orientation=orientation, gaze=gaze, posture=posture,
            gesture="raised hand" if raised else "none",
            distraction="phone" if phone.any() else "none",
            proximity=proximity, demographic=demographic, occluded=occluded, confidence=round(conf, 3),
        )

    # ---- heads above an occluder ---------------------------------------------------------------------------
    def head_band(self, img: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The heads-only pass's whole-band work: the band's first row and its dark-hair, grey-hair and
        hair-or-skin masks. A head 0.8-2.3 m above the ground and at least 3 m away lies in a band of rows around
        the horizon (camera model); searching only there keeps the pass cheap."""
        r0 = max(0, int(self.cy - self.f * (2.3 - self.h) / 3.0))
        r1 = min(img.shape[0], int(self.cy + self.f * (self.h - 0.8) / 3.0) + 1)
        band = img[r0:r1]
        hair_d = cv2.inRange(band, *_colour_box(palette.HAIR_DARK, 14))
        hair_g = cv2.inRange(band, *_colour_box(palette.HAIR_GREY, 8))
        either = cv2.bitwise_or(cv2.bitwise_or(hair_d, hair_g), cv2.inRange(band, *_colour_box(palette.SKIN, 14)))
        return r0, hair_d, hair_g, either

    def whole_frame_passes(self, img: np.ndarray) -> None:
        """Every pass of ``describe`` over the whole frame or band, and nothing per figure (``vpi-sumo
        bench-vision`` times them alone): the flat-shading check, the clothing mask and its pixel count and
        bounding rectangle, the heads-only band's masks and their count."""
        flat_share(img)
        mask = clothing_mask(img)
        if cv2.countNonZero(mask):
            cv2.boundingRect(mask)
        cv2.countNonZero(self.head_band(img)[3])

    def _heads_only(self, img: np.ndarray, taken: list[tuple[int, int, int, int]]) -> list[PedestrianObservation]:
        """Pedestrians of whom only the head shows (above a parked car): a hair-and-skin blob outside every
        figure already found. Distance from the head's size, so everything metric is coarse."""
        r0, hair_d, hair_g, either = self.head_band(img)
        if not cv2.countNonZero(either):
            return []
        # close the mask (eyes inside the face) only around its pixels: 2 px beyond them it stays empty
        bx, by, bw, bh = cv2.boundingRect(either)
        x0, y0 = max(0, bx - 2), max(0, by - 2)
        head = cv2.morphologyEx(either[y0:by + bh + 2, x0:bx + bw + 2], cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        out = []
        for hx, hy, w, h in _blobs(head):
            x, yb = hx + x0, hy + y0  # band column and row
            y = yb + r0  # image row
            comp = head[hy:hy + h, hx:hx + w] > 0
            area = int(comp.sum())
            if area < 6 or not (0.5 <= w / h <= 2.0):
                continue
            if any(x + w >= bx0 - (bx1 - bx0) // 3 and x <= bx1 + (bx1 - bx0) // 3 and
                   y + h >= by0 - (by1 - by0) // 3 and y <= by1 for bx0, by0, bx1, by1 in taken):
                continue
            grey = int((hair_g[yb:yb + h, x:x + w][comp] > 0).sum())
            hair_px = int((hair_d[yb:yb + h, x:x + w][comp] > 0).sum()) + grey
            if hair_px < 0.2 * area:  # a hand, not a head
                continue
            z = self.f * HEAD_DIAMETER_M / max(w, h)
            height = self.h + (self.cy - y) * z / self.f
            lateral = (x + w / 2.0 - self.cx) * z / self.f
            if grey / max(hair_px, 1) >= float(self.config["grey_hair_share"]):
                demographic: AgeGroup = "senior"
            else:
                demographic = "child" if height < float(self.config["child_max_height_m"]) else "adult"
            skin = _match(img[y:y + h, x:x + w], palette.SKIN)
            eyes = _match(img[y:y + h, x:x + w], palette.EYES, 10)
            gaze = read_gaze(skin, eyes, comp | eyes, False, lateral, z)
            out.append(PedestrianObservation(
                location=location_phrase(z, lateral), bbox=(x, y, x + w, y + h), distance_m=round(z, 2),
                lateral_m=round(lateral, 2), height_m=round(height, 2), gaze=gaze, gesture="none",
                distraction="none",
                proximity="unknown", demographic=demographic, occluded=True,
                confidence=round(float(np.clip(h / 90.0, 0.1, 0.5)) * 0.5, 3)))
        return out

    # ---- proximity from ground colours around the feet ------------------------------------------------------
    def _ground_classes(self, img: np.ndarray, samples: list[tuple[float, float]]) -> list[str | None]:
        """The ground class seen at each ground point (depth z, lateral x) through the camera model (None: off
        the image, too close, or no ground colour); the pixels are read in one go."""
        where: list[tuple[int, int] | None] = []
        for z, x in samples:
            if z <= 0.5:
                where.append(None)
                continue
            u = self.cx + self.f * x / z
            v = self.cy + self.f * self.h / z
            ui, vi = int(u), int(v)
            where.append((vi, ui) if 0 <= ui < img.shape[1] and 0 <= vi < img.shape[0] else None)
        hits = [w for w in where if w is not None]
        if not hits:
            return [None] * len(samples)
        rows, cols = zip(*hits, strict=True)
        pixels = iter(img[list(rows), list(cols)].tolist())
        return [None if w is None else _ground_colour_class(tuple(next(pixels))) for w in where]

    def _proximity(self, img: np.ndarray, z: float, lateral: float, occluded: bool) -> str:
        # a ring of ground samples around the feet (the figure itself covers the centre), and a wider one that
        # looks for a crosswalk nearby
        ring = [(dz, dx) for dz in (-0.5, -0.3, 0.0, 0.3, 0.5) for dx in (-0.8, -0.55, -0.35, 0.35, 0.55, 0.8)]
        wide = [(dz, dx) for dz in (-2.0, -1.0, 0.0, 1.0, 2.0) for dx in (-2.5, -1.5, 1.5, 2.5)]
        classes = self._ground_classes(img, [(z + dz, lateral + dx) for dz, dx in ring + wide])
        near: dict[str, int] = {}
        for (_, dx), c in zip(ring, classes, strict=False):
            if c == "curb" and abs(dx) > 0.6:
                c = "walk"  # a curb this far from the feet is not the one they stand at
            if c:
                near[c] = near.get(c, 0) + 1
        zebra_near = "zebra" in classes[len(ring):]
        if not near:
            return "unknown" if occluded else "in the roadway"
        if near.get("zebra", 0) >= 2 and near.get("zebra", 0) + near.get("road", 0) >= near.get("walk", 0):
            return "on the crosswalk"
        if near.get("curb", 0) >= 1 and near.get("walk", 0) >= 1:
            return "at the curb next to the crosswalk" if zebra_near else "at the curb"
        if near.get("walk", 0) + near.get("verge", 0) >= near.get("road", 0) + near.get("zebra", 0):
            return "on the sidewalk"
        if near.get("curb", 0):
            return "at the curb"
        return "in the roadway"


def _dilated_blobs(mask: np.ndarray, k: int) -> list[tuple[int, int, int, int]]:
    """``_blobs(cv2.dilate(mask, k x k))``, dilating only around the pixels there are (most of a frame has
    none): outside their bounding rectangle grown by k // 2 the dilated mask is empty anyway."""
    if not cv2.countNonZero(mask):
        return []
    x, y, w, h = cv2.boundingRect(mask)
    r = k // 2
    x0, y0 = max(0, x - r), max(0, y - r)
    x1, y1 = min(mask.shape[1], x + w + r), min(mask.shape[0], y + h + r)
    grown = cv2.dilate(mask[y0:y1, x0:x1], np.ones((k, k), np.uint8))
    return [(bx + x0, by + y0, bw, bh) for bx, by, bw, bh in _blobs(grown)]


def _blobs(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Bounding boxes (x, y, w, h) of the 8-connected blobs of a mask; the labelling runs only on the
    rectangle that holds any pixels (most of a frame holds none)."""
    if not cv2.countNonZero(mask):
        return []
    rx, ry, rw, rh = cv2.boundingRect(mask)
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask[ry:ry + rh, rx:rx + rw], connectivity=8)
    return [(int(s[0]) + rx, int(s[1]) + ry, int(s[2]), int(s[3])) for s in stats[1:n]]


def flat_share(img: np.ndarray, row_step: int = 16) -> float:
    """Share of pixels (every ``row_step``-th row) identical to their right-hand neighbour (compared as one
    32-bit word per pixel)."""
    rows = cv2.cvtColor(img[::row_step], cv2.COLOR_BGR2BGRA).view(np.uint32)[:, :, 0]
    same = np.count_nonzero(rows[:, 1:] == rows[:, :-1])
    return same / (rows.shape[0] * (rows.shape[1] - 1))


_GROUND_CLASSES: tuple[tuple[str, tuple[palette.Colour, ...]], ...] = (
    ("zebra", (palette.ZEBRA,)),
    ("road", (palette.ASPHALT, palette.JUNCTION, palette.LANE_MARK, palette.CENTRE_LINE)),
    ("walk", (palette.SIDEWALK, palette.WALKING_AREA)),
    ("curb", (palette.CURB,)),
    ("verge", (palette.TERRAIN,)),
)


@functools.lru_cache(maxsize=4096)
def _ground_colour_class(px: tuple[int, int, int]) -> str | None:
    """The first ground class with a colour within 6 of the pixel in every channel."""
    for name, colours in _GROUND_CLASSES:
        for c in colours:
            if all(abs(p - q) <= 6 for p, q in zip(px, c, strict=True)):
                return name
    return None


def read_gaze(skin: np.ndarray, eyes: np.ndarray, head_mask: np.ndarray, phone_seen: bool, lateral: float,
              z: float) -> str:
    """Gaze class from the visible skin cap of a head: its share of the head says toward / away from the
    camera, its sideways offset the direction in the image; a cap low in the head with a phone in view is
    looking down. Turned into roadway terms with the pedestrian's bearing (``lateral``, ``z``)."""
    n_head = int(head_mask.sum())
    if n_head < 3:
        return ""
    hy, hx = np.nonzero(head_mask)
    cx, cy = hx.mean(), hy.mean()
    r = max(0.5 * max(hx.max() - hx.min() + 1, hy.max() - hy.min() + 1), 0.5)
    smask = (skin | eyes) & head_mask
    frac = smask.sum() / n_head
    if smask.any():
        sy, sx = np.nonzero(smask)
        ox, oy = (sx.mean() - cx) / r, (sy.mean() - cy) / r
    else:
        ox = oy = 0.0
    if phone_seen and frac > 0.1 and oy > 0.12:
        return "down"
    s = float(np.clip(ox / 0.6, -1.0, 1.0))
    t = math.sqrt(max(0.0, 1 - s * s)) * (1.0 if frac > 0.22 else -1.0)
    if frac < 0.05:
        s, t = 0.0, -1.0
    norm = math.hypot(lateral, z)
    d = (lateral / norm, z / norm)
    e = (-d[0], -d[1])  # toward the camera
    r_img = (d[1], -d[0])  # image right at the pedestrian
    g = (s * r_img[0] + t * e[0], s * r_img[1] + t * e[1])
    return gaze_class(g, e, (-1.0 if lateral > 0 else 1.0, 0.0))


def gaze_class(g: tuple[float, float], to_camera: tuple[float, float], to_path: tuple[float, float]) -> str:
    """Gaze category from a ground-plane direction (shared with the evaluation's ground truth)."""
    if g[0] * to_camera[0] + g[1] * to_camera[1] > 0.8:
        return "toward the vehicle"
    if g[0] * to_path[0] + g[1] * to_path[1] > 0.5:
        return "toward the roadway"
    return "away from the roadway"


def orientation_class(b: tuple[float, float], to_path: tuple[float, float], in_road: bool = False) -> str:
    """Body orientation category from a ground-plane direction in camera axes (x right, z forward), shared
    with the ground truth. On the sidewalk: toward / along / away from the vehicle's path. In the roadway or on
    the crosswalk the path is under the pedestrian's feet: facing across the road (crossing) is facing the
    roadway, anything else runs along it."""
    if in_road:
        return "facing the roadway" if abs(b[0]) > 0.7071 else "parallel to the roadway"
    c = b[0] * to_path[0] + b[1] * to_path[1]
    if c > 0.5:
        return "facing the roadway"
    if c < -0.5:
        return "facing away from the roadway"
    return "parallel to the roadway"
