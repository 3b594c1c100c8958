"""Speed benchmark of the camera frame and the built-in describer (a benchmark, not a test).

Median and 90th-percentile wall time over ``n`` different evaluation scenes of: rendering one 1280 x 720 front
frame, describing it with the built-in describer, the two together (what the closed loop pays per trigger frame),
and, as a same-run reference that moves with the machine's load, encoding the frame as PNG. Targets: render +
describe <= 6 ms per frame; the older separate budgets (render <= 20 ms, describe <= 30 ms) still hold. OpenCV
runs on one thread, as in a sweep's workers.

Beside them, the part of that time no faster geometry code could remove: the renderer's drawing calls alone
(every ``cv2.fillPoly``, ``line`` and ``circle`` of the frame recorded with its arguments, then replayed onto a
fresh copy of the background) and the describer's passes over the whole frame (``whole_frame_passes``). The rest
is the Python that builds, culls, projects and clips the geometry and reads each figure.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import cv2
import numpy as np

from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import _background, render_front
from vpi_sumo.render.geometry import SceneGeometry
from vpi_sumo.vision.builtin import BuiltinDescriber
from vpi_sumo.vision.evaluation import layout_from_geometry, make_scene

FRAME_TARGET_MS = 6.0  # render + describe
RENDER_TARGET_MS = 20.0
DESCRIBE_TARGET_MS = 30.0


def _p90(values: list[float]) -> float:
    return sorted(values)[int(0.9 * (len(values) - 1))]


Call = tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]]


class _DrawingRecorder:
    """Stands in for the ``cv2`` module inside the renderer: every attribute is OpenCV's, and each drawing call
    is passed through and kept (without its image) to be replayed."""

    DRAWING = ("fillPoly", "line", "circle")

    def __init__(self) -> None:
        self.calls: list[Call] = []

    def __getattr__(self, name: str) -> Any:
        attr = getattr(cv2, name)
        if name not in self.DRAWING:
            return attr

        def draw(img: Any, *args: Any, **kwargs: Any) -> Any:
            self.calls.append((attr, args, kwargs))
            return attr(img, *args, **kwargs)
        return draw


@contextmanager
def recording_drawing_calls() -> Iterator[_DrawingRecorder]:
    """The renderer's OpenCV drawing calls while the block runs (front view and figures)."""
    from vpi_sumo.render import figure, front  # noqa: PLC0415

    recorder = _DrawingRecorder()
    saved = front.cv2, figure.cv2
    front.cv2 = figure.cv2 = recorder  # type: ignore[assignment]
    try:
        yield recorder
    finally:
        front.cv2, figure.cv2 = saved


def replay(calls: list[Call], background: np.ndarray) -> np.ndarray:
    """A fresh copy of ``background`` with the recorded drawing calls made on it, in order."""
    img = background.copy()
    for draw, args, kwargs in calls:
        draw(img, *args, **kwargs)
    return img


def bench_vision(geo: SceneGeometry, n: int = 100, seed: int = 1) -> dict[str, float]:
    """Median and 90th-percentile milliseconds per frame for render, describe, both, and PNG encoding; the
    medians of the drawing calls alone and of the describer's whole-frame passes."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # as in a sweep's workers
    try:
        return _bench_vision(geo, n, seed)
    finally:
        cv2.setNumThreads(threads)


def _bench_vision(geo: SceneGeometry, n: int, seed: int) -> dict[str, float]:
    describer = BuiltinDescriber(BuiltinDescriber.default_config())
    lay = layout_from_geometry(geo)
    scenes = [make_scene(geo, i, seed, lay=lay) for i in range(n)]
    warm = render_front(geo, scenes[0].snapshot, scenes[0].camera)  # geometry caches, outside the timing
    describer.describe(warm)
    render_ms, describe_ms, png_ms, drawing_ms, passes_ms = [], [], [], [], []
    for sc in scenes:
        t0 = time.perf_counter()
        img = render_front(geo, sc.snapshot, sc.camera)
        t1 = time.perf_counter()
        describer.describe(img)
        t2 = time.perf_counter()
        cv2.imencode(".png", img)
        t3 = time.perf_counter()
        describer.whole_frame_passes(img)
        t4 = time.perf_counter()
        with recording_drawing_calls() as recorder:
            render_front(geo, sc.snapshot, sc.camera)
        background = _background_of(sc.snapshot, sc.camera)
        t5 = time.perf_counter()
        replay(recorder.calls, background)
        t6 = time.perf_counter()
        render_ms.append((t1 - t0) * 1000)
        describe_ms.append((t2 - t1) * 1000)
        png_ms.append((t3 - t2) * 1000)
        passes_ms.append((t4 - t3) * 1000)
        drawing_ms.append((t6 - t5) * 1000)
    total_ms = [r + d for r, d in zip(render_ms, describe_ms, strict=True)]
    r, d, t, p = (statistics.median(v) for v in (render_ms, describe_ms, total_ms, png_ms))
    ratio = (lambda x: x / p) if p else (lambda x: float("nan"))
    return {"frames": float(n), "render_ms": r, "describe_ms": d, "total_ms": t, "png_ms": p,
            "render_p90_ms": _p90(render_ms), "describe_p90_ms": _p90(describe_ms), "total_p90_ms": _p90(total_ms),
            "render_over_png": ratio(r), "describe_over_png": ratio(d), "total_over_png": ratio(t),
            "drawing_calls_ms": statistics.median(drawing_ms),
            "whole_frame_passes_ms": statistics.median(passes_ms)}


def _background_of(snapshot: Any, camera: PinholeCamera | None) -> np.ndarray:
    cam = camera or PinholeCamera.from_ego(snapshot.ego)
    return _background(cam.image_height, cam.width, int(round(cam.cy)))


def format_bench(result: dict[str, float], source: object = "") -> str:
    """The benchmark as printed by ``vpi-sumo bench-vision``: one line per stage, the sum against its target."""

    def line(label: str, key: str, target: float) -> str:
        ok = "ok" if result[f"{key}_ms"] <= target else "MISSED"
        return (f"{label:<8} median {result[f'{key}_ms']:6.2f} ms  p90 {result[f'{key}_p90_ms']:6.2f} ms  "
                f"target <= {target:g} ms  {ok}")

    where = f", {source}" if source else ""
    floor = result["drawing_calls_ms"] + result["whole_frame_passes_ms"]
    rest = result["total_ms"] - floor
    return "\n".join([
        f"frames: {int(result['frames'])} (1280x720 front camera{where})",
        line("render", "render", RENDER_TARGET_MS),
        line("describe", "describe", DESCRIBE_TARGET_MS),
        line("render+describe", "total", FRAME_TARGET_MS),
        f"reference: PNG encode of the same frame median {result['png_ms']:.2f} ms (render = "
        f"{result['render_over_png']:.2f}x, describe = {result['describe_over_png']:.2f}x, render+describe = "
        f"{result['total_over_png']:.2f}x)",
        f"of which no geometry code could save: the drawing calls alone (replayed onto the background) median "
        f"{result['drawing_calls_ms']:.2f} ms, the describer's whole-frame passes median "
        f"{result['whole_frame_passes_ms']:.2f} ms; together {floor:.2f} ms, so {rest:.2f} ms of render+describe "
        "is Python building, culling, projecting and clipping the geometry and reading each figure",
    ])
