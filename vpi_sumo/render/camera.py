"""The ego's front camera: an exact pinhole model (paper Sec. 3.1, perception layer).

1280 x 720 px, 120 deg horizontal field of view, mounted 1.2 m forward of the vehicle centre and 1.4 m above
the ground, zero pitch and roll, looking along the ego heading. Square pixels, principal point at the image
centre, so the focal length is f = (W / 2) / tan(HFOV / 2) = 369.5 px and the vertical field of view 88.5 deg.

Camera frame: x right, y down, z forward (optical axis). A world point (X, Y, Z_up) maps to
``x_c = <p - c, right>``, ``y_c = h - Z_up``, ``z_c = <p - c, forward>``; pixel ``u = cx + f x_c / z_c``,
``v = cy + f y_c / z_c`` with ``(cx, cy) = (W/2, H/2)``, so the image borders are u = 0 and u = W.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from vpi_sumo.records import VehicleView, heading_to_unit

IMAGE_WIDTH = 1280
IMAGE_HEIGHT = 720
HFOV_DEG = 120.0
MOUNT_FORWARD_M = 1.2  # forward of the vehicle centre
MOUNT_HEIGHT_M = 1.4


def focal_length_px(width: int = IMAGE_WIDTH, hfov_deg: float = HFOV_DEG) -> float:
    return (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)


@dataclass(frozen=True)
class PinholeCamera:
    """A level pinhole camera at world (x, y, height) looking along a SUMO heading (0 = north, clockwise)."""

    x: float
    y: float
    heading_deg: float
    height: float = MOUNT_HEIGHT_M
    width: int = IMAGE_WIDTH
    image_height: int = IMAGE_HEIGHT
    hfov_deg: float = HFOV_DEG

    @classmethod
    def from_ego(cls, ego: VehicleView, forward_m: float = MOUNT_FORWARD_M,
                 height_m: float = MOUNT_HEIGHT_M) -> PinholeCamera:
        """The paper's mounting: ``forward_m`` ahead of the vehicle centre (SUMO gives the front bumper)."""
        cx, cy = ego.centre()
        ux, uy = heading_to_unit(ego.heading_deg)
        return cls(x=cx + ux * forward_m, y=cy + uy * forward_m, heading_deg=ego.heading_deg, height=height_m)

    # ---- intrinsics -----------------------------------------------------------------------------------------
    @functools.cached_property
    def f(self) -> float:
        return focal_length_px(self.width, self.hfov_deg)

    @property
    def cx(self) -> float:
        return self.width / 2.0

    @property
    def cy(self) -> float:
        return self.image_height / 2.0

    @functools.cached_property
    def forward(self) -> tuple[float, float]:
        return heading_to_unit(self.heading_deg)

    @functools.cached_property
    def right(self) -> tuple[float, float]:
        fx, fy = self.forward
        return fy, -fx  # forward rotated 90 deg clockwise

    # ---- transforms -----------------------------------------------------------------------------------------
    def to_camera(self, points_world_xyz: np.ndarray) -> np.ndarray:
        """World (N, 3) [x, y, z_up] -> camera (N, 3) [right, down, forward]."""
        p = np.asarray(points_world_xyz, dtype=np.float64).reshape(-1, 3)
        fx, fy = self.forward
        rx, ry = self.right
        dx = p[:, 0] - self.x
        dy = p[:, 1] - self.y
        out = np.empty_like(p)
        out[:, 0] = dx * rx + dy * ry
        out[:, 1] = self.height - p[:, 2]
        out[:, 2] = dx * fx + dy * fy
        return out

    def project_camera(self, cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) with z > 0 -> pixels (N, 2)."""
        inv = self.f / cam[:, 2]
        out = np.empty((cam.shape[0], 2))
        out[:, 0] = self.cx + cam[:, 0] * inv
        out[:, 1] = self.cy + cam[:, 1] * inv
        return out

    def project(self, points_world_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) and depth z_c (N,) of world points; points with depth <= 0 get NaN pixels."""
        cam = self.to_camera(points_world_xyz)
        depth = cam[:, 2].copy()
        pix = np.full((cam.shape[0], 2), np.nan)
        ok = depth > 1e-9
        if ok.any():
            pix[ok] = self.project_camera(cam[ok])
        return pix, depth

    def ground_distance_from_row(self, v: float) -> float | None:
        """Inverse of the ground projection: depth z_c of the ground point seen at image row ``v``."""
        dv = v - self.cy
        if dv <= 0:
            return None
        return self.f * self.height / dv
