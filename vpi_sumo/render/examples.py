"""Example frames for the docs: a child, an adult and a senior at 10 m and 25 m, with and without a parked car.

``write_gallery`` reproduces the images in ``docs/images/`` from the project network, so the documentation
shows what the renderer really draws: ``python -m vpi_sumo.render.examples [NET] [OUT_DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

from vpi_sumo.records import PedestrianView, SceneSnapshot, VehicleView, VisualCues
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import render_front
from vpi_sumo.render.geometry import SceneGeometry, load_geometry
from vpi_sumo.render.topdown import render_topdown, side_by_side


def trio(cam: PinholeCamera, distance: float) -> tuple[PedestrianView, ...]:
    """Child, adult and senior side by side on the right sidewalk, ``distance`` m ahead of the camera."""
    y = cam.y + distance
    return (
        PedestrianView("ped-1", 7.7, y, 1.25, 0.32, "child", VisualCues(270.0, 200.0, "standing", "none", False)),
        PedestrianView("ped-2", 8.6, y + 0.4, 1.78, 0.45, "adult",
                       VisualCues(270.0, 270.0, "walking", "none", True), walk_phase=1.3),
        PedestrianView("ped-4", 9.5, y - 0.3, 1.66, 0.42, "senior",
                       VisualCues(250.0, 220.0, "standing", "raised_hand", False), stooped=True, cane=True),
    )


def scene(distance: float, parked: bool) -> SceneSnapshot:
    ego = VehicleView("ego", "ego", 1.75, -45.0, 0.0, speed=7.8)
    cam = PinholeCamera.from_ego(ego)
    vehicles: tuple[VehicleView, ...] = (VehicleView("oncoming", "vehicle", -5.25, -12.0, 180.0,
                                                     color=(200, 200, 200)),)
    if parked:
        # in the curb lane, on the line of sight to the trio's feet
        vehicles += (VehicleView("parked", "parked", 5.25, cam.y + distance * 0.55 + 1.0, 0.0, height=1.3,
                                 color=(60, 60, 170)),)
    peds = trio(cam, distance)
    tracks = {p.id: tuple((p.x, p.y - 0.1 * k) for k in range(30, 0, -1)) for p in peds}
    return SceneSnapshot(0.0, ego, vehicles, peds, tracks=tracks, ego_path=((1.75, -80.0), (1.75, 40.0)),
                         alpha=1.4)


def crop_around(img: np.ndarray, cam: PinholeCamera, peds: tuple[PedestrianView, ...], scale: int) -> np.ndarray:
    pts = np.array([[p.x, p.y, 0.0] for p in peds] + [[p.x, p.y, p.height_m + 0.5] for p in peds])
    pix, _ = cam.project(pts)
    u0, v0 = np.floor(pix.min(axis=0)).astype(int) - 40
    u1, v1 = np.ceil(pix.max(axis=0)).astype(int) + 40
    u0, v0 = max(u0, 0), max(v0, 0)
    c = img[v0:v1, u0:u1]
    return cv2.resize(c, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def write_gallery(geo: SceneGeometry, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for d, scale in ((10.0, 2), (25.0, 4)):
        for parked in (False, True):
            snap = scene(d, parked)
            cam = PinholeCamera.from_ego(snap.ego)
            img = render_front(geo, snap, cam)
            name = f"pedestrians_{int(d)}m{'_parked_car' if parked else ''}"
            path = out_dir / f"{name}.png"
            cv2.imwrite(str(path), crop_around(img, cam, snap.pedestrians, scale))
            written.append(path)
            if d == 10.0 and parked:
                full = out_dir / "front_and_topdown.png"
                cv2.imwrite(str(full), side_by_side(img, render_topdown(geo, snap, metres=60.0)))
                written.append(full)
    return written


if __name__ == "__main__":
    net = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("networks/town_zebra.net.xml")
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path("docs/images")
    for p in write_gallery(load_geometry(net), out):
        print(p)
