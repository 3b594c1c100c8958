from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from vpi_sumo.records import PedestrianView, SceneSnapshot, VehicleView, VisualCues
from vpi_sumo.render import palette
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import clip_polygon, render_front

EGO = VehicleView("ego", "ego", 1.75, -40.0, 0.0)  # inner northbound lane of the south arm
CAM = PinholeCamera.from_ego(EGO)


def ped(x: float, y: float, age: str = "adult", height: float = 1.75, **cues) -> PedestrianView:
    c = dict(body_heading_deg=270.0, gaze_heading_deg=270.0, posture="standing", gesture="none", phone=False)
    c.update(cues)
    return PedestrianView("p", x, y, height, 0.42, age, VisualCues(**c))  # type: ignore[arg-type]


def clothing(img: np.ndarray) -> np.ndarray:
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    return cv2.inRange(hsv, (0, palette.CLOTHING_MIN_SAT, palette.CLOTHING_MIN_VAL), (180, 255, 255)) > 0


def pixel_at(img: np.ndarray, world: tuple[float, float, float]) -> tuple[int, ...]:
    pix, depth = CAM.project(np.array([world]))
    assert depth[0] > 0
    u, v = np.floor(pix[0]).astype(int)
    return tuple(int(c) for c in img[v, u])


@pytest.fixture(scope="module")
def empty(geo) -> np.ndarray:
    return render_front(geo, SceneSnapshot(0.0, EGO))


def test_frame_format_and_horizon(empty) -> None:
    assert empty.shape == (720, 1280, 3) and empty.dtype == np.uint8
    assert tuple(empty[100, 640]) == palette.SKY  # straight up the road: open sky
    assert tuple(empty[715, 640]) == palette.ASPHALT  # right in front of the bonnet: our lane


def test_projected_world_points_show_the_right_surfaces(empty) -> None:
    assert pixel_at(empty, (3.5, -25.0, 0.0)) == palette.ASPHALT  # lane between the two lane centres
    assert pixel_at(empty, (0.0, -25.0, 0.0)) == palette.CENTRE_LINE  # the double centre line at x = 0
    assert pixel_at(empty, (8.5, -25.0, 0.0)) == palette.SIDEWALK
    assert pixel_at(empty, (7.15, -25.0, 0.0)) == palette.CURB
    assert pixel_at(empty, (-3.5, -24.6, 0.0)) == palette.LANE_MARK or pixel_at(
        empty, (-3.5, -24.6, 0.0)) == palette.ASPHALT  # dashed divider: mark or gap
    # the zebra bars of the south crosswalk (y = -11.5 .. -7.5): sample along its centre line
    hits = {pixel_at(empty, (x, -9.5, 0.0)) for x in np.arange(-5.0, 5.0, 0.25)}
    assert palette.ZEBRA in hits and palette.JUNCTION in hits


def test_figure_height_matches_the_pinhole_model(geo) -> None:
    for age, h in (("child", 1.2), ("adult", 1.85)):
        p = ped(7.5, CAM.y + 12.0, age=age, height=h)
        mask = clothing(render_front(geo, SceneSnapshot(0.0, EGO, (), (p,))))
        ys, _ = np.nonzero(mask)
        ground_v = CAM.cy + CAM.f * CAM.height / 12.0
        assert abs(ys.max() + 0.5 - ground_v) <= 2.0  # the soles touch the ground row (nearest foot)
        # clothing stops below the head: its top is within a head-and-neck height under f H / z
        top_expected = ground_v - CAM.f * h / 12.0
        assert top_expected < ys.min() < top_expected + CAM.f * (h / 4.0) / 12.0


def test_a_parked_car_hides_what_is_behind_it_but_not_what_is_in_front(geo) -> None:
    car = VehicleView("pk", "parked", 5.25, CAM.y + 10.0, 0.0, height=1.45)  # covers z = 5.4 .. 10 m
    behind = ped(8.5, CAM.y + 14.0)
    alone = clothing(render_front(geo, SceneSnapshot(0.0, EGO, (), (behind,)))).sum()
    hidden = clothing(render_front(geo, SceneSnapshot(0.0, EGO, (car,), (behind,)))).sum()
    assert alone > 300 and hidden < 0.5 * alone
    front = ped(4.0, CAM.y + 4.0)
    a = clothing(render_front(geo, SceneSnapshot(0.0, EGO, (), (front,))))
    b = clothing(render_front(geo, SceneSnapshot(0.0, EGO, (car,), (front,))))
    assert a.sum() > 1000 and (a == b).all()  # in front of the car: untouched


def test_things_behind_the_camera_are_clipped(geo, empty) -> None:
    behind = (ped(1.75, CAM.y - 3.0),)
    car = (VehicleView("v", "vehicle", 1.75, CAM.y - 2.0, 0.0),)
    img = render_front(geo, SceneSnapshot(0.0, EGO, car, behind))
    assert (img == empty).all()


def test_a_car_straddling_the_camera_plane_is_clipped_not_wrapped(geo, empty) -> None:
    beside = VehicleView("v", "vehicle", 5.25, CAM.y + 2.0, 0.0)  # from 2.6 m behind to 2 m ahead, to the right
    img = render_front(geo, SceneSnapshot(0.0, EGO, (beside,)))
    changed = (img != empty).any(axis=2)
    cols = np.nonzero(changed.any(axis=0))[0]
    assert cols.min() > 640  # only on the right half: nothing leaked to the left


def test_cues_are_drawn(geo) -> None:
    base = ped(6.0, CAM.y + 8.0, body_heading_deg=180.0, gaze_heading_deg=180.0)
    img = render_front(geo, SceneSnapshot(0.0, EGO, (), (base,)))
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    top_plain = np.nonzero(clothing(img).any(axis=1))[0].min()
    raised = render_front(geo, SceneSnapshot(0.0, EGO, (), (ped(6.0, CAM.y + 8.0, gesture="raised_hand"),)))
    assert np.nonzero(clothing(raised).any(axis=1))[0].min() < top_plain - 15  # an arm above the head
    phone = render_front(geo, SceneSnapshot(0.0, EGO, (), (ped(6.0, CAM.y + 8.0, body_heading_deg=180.0,
                                                              gaze_heading_deg=180.0, phone=True),)))
    assert (phone == palette.PHONE).all(axis=2).sum() >= 4 and not (img == palette.PHONE).all(axis=2).any()
    # facing the camera the face is skin; facing away only hair shows
    away = render_front(geo, SceneSnapshot(0.0, EGO, (), (ped(6.0, CAM.y + 8.0, body_heading_deg=0.0,
                                                             gaze_heading_deg=0.0),)))
    assert (img == palette.SKIN).all(axis=2).sum() > 3 * (away == palette.SKIN).all(axis=2).sum()
    # the backpack is on the back: visible from behind, hidden from the front
    pack_front = ((hsv[:, :, 0] >= 9) & (hsv[:, :, 0] <= 24) & clothing(img)).sum()
    hsv_a = cv2.cvtColor(away, cv2.COLOR_BGR2HSV)
    pack_back = ((hsv_a[:, :, 0] >= 9) & (hsv_a[:, :, 0] <= 24) & clothing(away)).sum()
    assert pack_back > 50 and pack_front < 0.2 * pack_back


def test_walking_spreads_the_legs(geo) -> None:
    def legs_width(posture: str) -> int:
        p = PedestrianView("p", 7.0, CAM.y + 8.0, 1.75, 0.42, "adult",
                           VisualCues(270.0, 270.0, posture, "none", False), walk_phase=math.pi / 2)
        img = render_front(geo, SceneSnapshot(0.0, EGO, (), (p,)))
        hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
        legs = clothing(img) & ((hsv[:, :, 0] >= 100) & (hsv[:, :, 0] <= 125) | (hsv[:, :, 0] <= 8))
        ys, xs = np.nonzero(legs)
        low = xs[ys >= ys.max() - 5]
        return int(low.max() - low.min())

    assert legs_width("walking") > 2 * legs_width("standing")


def test_clip_polygon_against_the_near_plane() -> None:
    square = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, -1.0], [1.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    out = clip_polygon(square, np.array([0.0, 0.0, 1.0]), 0.5)
    assert len(out) == 4 and out[:, 2].min() == pytest.approx(0.5)
    assert len(clip_polygon(square, np.array([0.0, 0.0, 1.0]), 2.0)) == 0
    assert clip_polygon(square, np.array([0.0, 0.0, 1.0]), -5.0) is square


def test_culling_covered_walls_changes_no_pixel(geo, monkeypatch) -> None:
    from vpi_sumo.render import front
    from vpi_sumo.vision.evaluation import make_scene

    scenes = [make_scene(geo, i, seed=5) for i in range(6)]
    culled = [render_front(geo, s.snapshot, s.camera) for s in scenes]
    monkeypatch.setattr(front, "_unhidden", lambda order, cc, cam: [int(i) for i in order])
    for s, img in zip(scenes, culled, strict=True):
        assert (render_front(geo, s.snapshot, s.camera) == img).all()
