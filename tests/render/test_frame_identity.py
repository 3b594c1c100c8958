"""Frames and built-in descriptions are frozen byte for byte (the episodes' decisions depend on them).

``fixtures/frame_reference.json`` holds a fixed, varied set of scenes (evaluation scenes on both networks,
closed-loop frames, crowded and odd camera poses; written out in full, so that changes to the scene generators
cannot move them) and, for each, the sha256 of the rendered front frame, of the built-in describer's text and
of its parsed observations. A speed-up of the renderer or the describer must leave all
of them unchanged. ``make_frame_reference.py`` (run by hand, only on purpose) writes the file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from functools import cache
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from vpi_sumo.records import PedestrianView, SceneSnapshot, VehicleView, VisualCues
from vpi_sumo.render import front, palette
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import render_front
from vpi_sumo.render.geometry import SceneGeometry, load_geometry
from vpi_sumo.vision import builtin
from vpi_sumo.vision.builtin import BuiltinDescriber

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
REFERENCE = HERE / "fixtures" / "frame_reference.json"


# ---- scenes as JSON (exact: json writes floats with repr) ------------------------------------------------------

def scene_to_json(snap: SceneSnapshot, camera: PinholeCamera | None) -> dict[str, Any]:
    """What the front view reads of a scene (tracks, path and tier rings are top-down only)."""
    return {
        "t": snap.t,
        "camera": None if camera is None else dataclasses.asdict(camera),
        "ego": dataclasses.asdict(snap.ego),
        "vehicles": [dataclasses.asdict(v) for v in snap.vehicles],
        "pedestrians": [dataclasses.asdict(p) for p in snap.pedestrians],
    }


def _vehicle(d: dict[str, Any]) -> VehicleView:
    return VehicleView(**{**d, "color": tuple(d["color"])})


def _pedestrian(d: dict[str, Any]) -> PedestrianView:
    return PedestrianView(**{**d, "cues": VisualCues(**d["cues"])})


def scene_from_json(d: dict[str, Any]) -> tuple[SceneSnapshot, PinholeCamera | None]:
    snap = SceneSnapshot(
        d["t"], _vehicle(d["ego"]), tuple(_vehicle(v) for v in d["vehicles"]),
        tuple(_pedestrian(p) for p in d["pedestrians"]))
    return snap, None if d["camera"] is None else PinholeCamera(**d["camera"])


# ---- what is frozen ---------------------------------------------------------------------------------------------

def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def image_sha(img: np.ndarray) -> str:
    return _sha(f"{img.shape}{img.dtype}".encode() + np.ascontiguousarray(img).tobytes())


@cache
def describer() -> BuiltinDescriber:
    return BuiltinDescriber(BuiltinDescriber.default_config())


@cache
def geometry(net: str) -> SceneGeometry:
    return load_geometry(REPO / net)


def frame_hashes(net: str, scene: dict[str, Any]) -> dict[str, str]:
    """The hashes of one scene: front frame, description text, parsed observations."""
    geo = geometry(net)
    snap, cam = scene_from_json(scene)
    img = render_front(geo, snap, cam)
    desc = describer().describe(img)
    obs = json.dumps([dataclasses.asdict(o) for o in desc.pedestrians], sort_keys=True)
    return {"frame_sha256": image_sha(img), "description_sha256": _sha(desc.text.encode()),
            "observations_sha256": _sha(obs.encode())}


def load_reference() -> list[dict[str, Any]]:
    return json.loads(REFERENCE.read_text())["scenes"]


# ---- the test ---------------------------------------------------------------------------------------------------

def test_reference_is_varied() -> None:
    scenes = load_reference()
    assert len(scenes) >= 100
    assert {s["net"] for s in scenes} == {"networks/town_signalised.net.xml", "networks/town_zebra.net.xml"}
    assert sum(len(s["scene"]["pedestrians"]) >= 3 for s in scenes) >= 3
    assert any(s["scene"]["ego"]["heading_deg"] % 90 != 0 for s in scenes)
    assert len({s["frame_sha256"] for s in scenes}) == len(scenes)
    assert len({s["description_sha256"] for s in scenes}) > 0.6 * len(scenes)


def test_frames_and_descriptions_are_unchanged() -> None:
    mismatched = []
    for s in load_reference():
        got = frame_hashes(s["net"], s["scene"])
        bad = sorted(k for k, v in got.items() if s[k] != v)
        if bad:
            mismatched.append(f"{s['name']}: {', '.join(bad)}")
    assert not mismatched, f"{len(mismatched)} scenes differ:\n" + "\n".join(mismatched)


# ---- the fast building blocks equal the plain ones on arbitrary input ------------------------------------------

def test_batched_clipper_equals_the_plain_clipper() -> None:
    """The renderer's clipper (every polygon at once, each plane applied to all of them) against
    ``clip_to_frustum`` then projection, polygon by polygon, on random camera-space polygons, many of them crossing
    or touching the planes; in one batch of 4,000 and in batches of one, two and three."""
    cam = PinholeCamera(0.0, 0.0, 0.0)
    k = front._frustum(cam.width, cam.f)[0]
    rng = np.random.default_rng(11)
    polys = []
    for _ in range(4000):
        n = int(rng.integers(3, 9))
        z = rng.choice([rng.uniform(-5.0, 60.0), front.NEAR_M], size=n, p=[0.8, 0.2])
        x = rng.uniform(-1.5, 1.5, n) * k * np.abs(z) + rng.choice([0.0, 1.0], n) * rng.normal(0, 0.5, n)
        on_plane = rng.random(n) < 0.15
        x[on_plane] = np.sign(rng.normal(size=on_plane.sum())) * k * z[on_plane]
        polys.append(np.column_stack([x, rng.uniform(-3.0, 1.4, n), z]))
    polys.append(np.zeros((2, 3)))  # less than a triangle to begin with
    batches = [polys] + [polys[i:i + size] for size in (1, 2, 3) for i in range(0, 300, size)]
    removed = 0
    for batch in batches:
        for poly, got in zip(batch, front._clip_project_many(batch, cam), strict=True):
            plain = front.clip_to_frustum(poly, cam)
            if len(plain) < 3:
                assert got is None
                removed += 1
            else:
                assert got is not None and np.array_equal(got, front._pixels(cam, plain))
    assert 100 < removed < 1000  # the planes did remove polygons, and not most of them
    assert front._clip_project_many([], cam) == []


def test_colour_matches_equal_the_plain_formula_for_every_colour() -> None:
    """Over all 2^24 BGR colours, the describer's colour matches (OpenCV inRange) equal the per-channel numpy
    test they replace."""
    code = np.arange(1 << 24, dtype=np.uint32)
    img = np.stack([code >> 16, (code >> 8) & 255, code & 255], axis=1).astype(np.uint8).reshape(4096, 4096, 3)
    for colour, tol in ((palette.SKIN, 14), (palette.HAIR_DARK, 14), (palette.HAIR_GREY, 8), (palette.EYES, 10)):
        plain = (np.abs(img.astype(np.int16) - np.array(colour, np.int16)) <= tol).all(axis=-1)
        assert np.array_equal(builtin._match(img, colour, tol), plain)


def test_clothing_mask_equals_opencv_hsv_for_every_colour() -> None:
    """Over all 2^24 BGR colours, the clothing mask read from max and min channel equals OpenCV's HSV
    conversion thresholded as the describer did before (saturation and value floors)."""
    code = np.arange(1 << 24, dtype=np.uint32)
    img = np.stack([code >> 16, (code >> 8) & 255, code & 255], axis=1).astype(np.uint8).reshape(4096, 4096, 3)
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    plain = cv2.inRange(hsv, (0, palette.CLOTHING_MIN_SAT, palette.CLOTHING_MIN_VAL), (180, 255, 255))
    got = builtin.clothing_mask(img)
    assert got.dtype == np.uint8 and set(np.unique(got)) <= {0, 255}
    assert np.count_nonzero(plain) > 0 and np.array_equal(got, plain)


def test_flat_share_equals_the_plain_count() -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        img = rng.integers(0, 256, (720, 1280, 3), dtype=np.uint8)
        img[:, rng.integers(0, 1280):] = rng.integers(0, 256, 3, dtype=np.uint8)  # a flat part
        img[rng.random((720, 1280)) < 0.2, 1] = 7
        rows = img[::16]
        assert builtin.flat_share(img) == float((rows[:, 1:] == rows[:, :-1]).all(axis=2).mean())


if __name__ == "__main__":  # pragma: no cover - a quick manual run
    raise SystemExit(pytest.main([__file__, "-q"]))
