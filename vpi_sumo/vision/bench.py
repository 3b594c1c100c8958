"""Speed benchmark of the camera frame and the built-in describer (issue 3, item 9: a benchmark, not a test).

Median wall time over ``n`` different evaluation scenes of: rendering one 1280 x 720 front frame, describing it
with the built-in describer, and, as a same-run reference, encoding the frame as PNG (what the loop does with
the trigger frame anyway). Targets: render <= 20 ms, describe <= 30 ms.
"""

from __future__ import annotations

import statistics
import time

import cv2

from vpi_sumo.render.front import render_front
from vpi_sumo.render.geometry import SceneGeometry
from vpi_sumo.vision.builtin import BuiltinDescriber
from vpi_sumo.vision.evaluation import layout_from_geometry, make_scene

RENDER_TARGET_MS = 20.0
DESCRIBE_TARGET_MS = 30.0


def bench_vision(geo: SceneGeometry, n: int = 100, seed: int = 1) -> dict[str, float]:
    """Median (and 90th-percentile) milliseconds per frame for render, describe and PNG encoding."""
    describer = BuiltinDescriber(BuiltinDescriber.default_config())
    lay = layout_from_geometry(geo)
    scenes = [make_scene(geo, i, seed, lay=lay) for i in range(n)]
    render_front(geo, scenes[0].snapshot, scenes[0].camera)  # warm the geometry caches outside the timing
    render_ms, describe_ms, png_ms = [], [], []
    for sc in scenes:
        t0 = time.perf_counter()
        img = render_front(geo, sc.snapshot, sc.camera)
        t1 = time.perf_counter()
        describer.describe(img)
        t2 = time.perf_counter()
        cv2.imencode(".png", img)
        t3 = time.perf_counter()
        render_ms.append((t1 - t0) * 1000)
        describe_ms.append((t2 - t1) * 1000)
        png_ms.append((t3 - t2) * 1000)
    r = statistics.median(render_ms)
    d = statistics.median(describe_ms)
    p = statistics.median(png_ms)
    return {"frames": float(n), "render_ms": r, "describe_ms": d, "png_ms": p,
            "render_p90_ms": sorted(render_ms)[int(0.9 * (n - 1))],
            "describe_p90_ms": sorted(describe_ms)[int(0.9 * (n - 1))],
            "render_over_png": r / p if p else float("nan"), "describe_over_png": d / p if p else float("nan")}
