from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vpi_sumo.records import VehicleView
from vpi_sumo.render.camera import PinholeCamera, focal_length_px

F = 640.0 / math.tan(math.radians(60.0))


def test_focal_length_from_120_degree_hfov() -> None:
    assert focal_length_px() == pytest.approx(369.504, abs=1e-3)
    assert PinholeCamera(0, 0, 0).f == pytest.approx(F)


def test_from_ego_mounts_1_2_m_ahead_of_the_vehicle_centre_at_1_4_m() -> None:
    # heading 90 = east; bumper at x = 10, length 4.6 -> centre x = 7.7 -> camera x = 8.9
    cam = PinholeCamera.from_ego(VehicleView("ego", "ego", 10.0, 5.0, 90.0, length=4.6))
    assert (cam.x, cam.y, cam.height) == (pytest.approx(8.9), pytest.approx(5.0), 1.4)
    assert (cam.width, cam.image_height, cam.hfov_deg) == (1280, 720, 120.0)


def test_known_world_points_land_on_known_pixels() -> None:
    cam = PinholeCamera(0.0, 0.0, 0.0)  # looking north from the origin, 1.4 m up
    pts = np.array([
        [0.0, 10.0, 1.4],  # on the optical axis -> principal point
        [0.0, 10.0, 0.0],  # ground 10 m ahead -> below the centre by f * 1.4 / 10
        [10.0 * math.tan(math.radians(60.0)), 10.0, 1.4],  # 60 deg right -> right image border
        [-2.0, 8.0, 3.4],  # 2 m left, 2 m above the camera
    ])
    pix, depth = cam.project(pts)
    np.testing.assert_allclose(depth, [10.0, 10.0, 10.0, 8.0])
    np.testing.assert_allclose(pix[0], [640.0, 360.0])
    np.testing.assert_allclose(pix[1], [640.0, 360.0 + F * 0.14])
    np.testing.assert_allclose(pix[2], [1280.0, 360.0], atol=1e-9)
    np.testing.assert_allclose(pix[3], [640.0 - F * 0.25, 360.0 - F * 0.25])


def test_heading_rotates_the_view() -> None:
    east = PinholeCamera(0.0, 0.0, 90.0)
    pix, depth = east.project(np.array([[10.0, 0.0, 1.4], [0.0, -5.0, 1.4]]))
    np.testing.assert_allclose(pix[0], [640.0, 360.0])
    assert depth[1] == pytest.approx(0.0, abs=1e-9)  # due south is beside an east-facing camera
    pix, _ = east.project(np.array([[10.0, -3.0, 1.4]]))
    assert pix[0, 0] > 640.0  # south of an east-facing camera is to its right


def test_points_behind_the_camera_have_no_pixel() -> None:
    pix, depth = PinholeCamera(0.0, 0.0, 0.0).project(np.array([[0.0, -5.0, 0.0], [1.0, 4.0, 0.0]]))
    assert depth[0] < 0 and np.isnan(pix[0]).all()
    assert np.isfinite(pix[1]).all()


@given(x=st.floats(-20, 20), y=st.floats(1.0, 60.0), heading=st.floats(0, 360))
def test_ground_row_inverts_the_ground_projection(x: float, y: float, heading: float) -> None:
    cam = PinholeCamera(3.0, -7.0, heading)
    # a ground point expressed in the camera's own axes, then placed in the world
    fx, fy = cam.forward
    rx, ry = cam.right
    world = np.array([[cam.x + rx * x + fx * y, cam.y + ry * x + fy * y, 0.0]])
    pix, depth = cam.project(world)
    assert depth[0] == pytest.approx(y)
    assert cam.ground_distance_from_row(pix[0, 1]) == pytest.approx(y, rel=1e-9)
    assert cam.ground_distance_from_row(cam.cy - 1.0) is None
