"""render layer: the ego's pinhole front camera and the top-down view, drawn with OpenCV from the SUMO network
geometry (``load_geometry``) and one ``SceneSnapshot``."""

from __future__ import annotations

from vpi_sumo.render.animation import write_animation
from vpi_sumo.render.camera import PinholeCamera
from vpi_sumo.render.front import render_front
from vpi_sumo.render.geometry import SceneGeometry, load_geometry
from vpi_sumo.render.topdown import render_topdown

__all__ = ["PinholeCamera", "SceneGeometry", "load_geometry", "render_front", "render_topdown", "write_animation"]
