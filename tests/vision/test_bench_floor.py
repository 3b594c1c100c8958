"""`vpi-sumo bench-vision`'s floor: the recorded drawing calls redraw the frame, and the bench leaves OpenCV as
it found it."""

from __future__ import annotations

import cv2
import numpy as np

from vpi_sumo.records import PedestrianView, SceneSnapshot, VehicleView, VisualCues
from vpi_sumo.render import figure, front
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import render_front
from vpi_sumo.vision.bench import bench_vision, recording_drawing_calls, replay

EGO = VehicleView("ego", "ego", 1.75, -45.0, 0.0)
CAM = PinholeCamera.from_ego(EGO)
PARKED = VehicleView("van", "parked", 4.0, -20.0, 0.0, length=5.0, width=2.0, height=2.2)


def _background() -> np.ndarray:
    return front._background(CAM.image_height, CAM.width, int(round(CAM.cy)))


def test_replayed_drawing_calls_redraw_a_frame_without_figures(geo) -> None:  # noqa: ANN001
    snap = SceneSnapshot(0.0, EGO, (PARKED,), ())
    plain = render_front(geo, snap, CAM)
    with recording_drawing_calls() as recorder:
        recorded = render_front(geo, snap, CAM)
    assert front.cv2 is cv2 and figure.cv2 is cv2  # put back
    assert np.array_equal(recorded, plain)
    assert len(recorder.calls) > 20
    assert np.array_equal(replay(recorder.calls, _background()), plain)


def test_with_a_pedestrian_only_the_head_is_not_a_drawing_call(geo) -> None:  # noqa: ANN001
    cues = VisualCues(body_heading_deg=270.0, gaze_heading_deg=180.0, posture="standing", gesture="none",
                      phone=False)
    ped = PedestrianView("p", 3.0, CAM.y + 8.0, 1.7, 0.44, "adult", cues, stooped=False)
    snap = SceneSnapshot(0.0, EGO, (), (ped,))
    plain = render_front(geo, snap, CAM)
    with recording_drawing_calls() as recorder:
        render_front(geo, snap, CAM)
    differ = np.nonzero((replay(recorder.calls, _background()) != plain).any(axis=2))
    assert len(differ[0]) > 0  # the head is painted pixel by pixel, not by OpenCV
    head_m = ped.height_m / 7.3  # an adult's head (render.figure)
    pix, depth = CAM.project(np.array([[ped.x, ped.y, ped.height_m - head_m / 2]]))
    diameter_px = CAM.f * head_m / depth[0]
    rows, cols = differ
    assert np.all(np.hypot(cols + 0.5 - pix[0, 0], rows + 0.5 - pix[0, 1]) <= diameter_px)


def test_bench_reports_the_floor_and_restores_the_thread_count(geo) -> None:  # noqa: ANN001
    before = cv2.getNumThreads()
    f = bench_vision(geo, n=3)
    assert cv2.getNumThreads() == before
    assert f["drawing_calls_ms"] > 0 and f["whole_frame_passes_ms"] > 0 and f["frames"] == 3.0
