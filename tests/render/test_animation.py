from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from vpi_sumo.errors import InputError
from vpi_sumo.render.animation import write_animation


def _frames(n: int = 4) -> list[np.ndarray]:
    out = []
    for i in range(n):
        f = np.zeros((48, 64, 3), np.uint8)
        f[:, : 16 * (i + 1)] = (0, 0, 255)  # red bar growing (BGR)
        out.append(f)
    return out


def test_gif_round_trip(tmp_path: Path) -> None:
    path = write_animation(_frames(), tmp_path / "a" / "ep.gif", fps=10.0)
    back = imageio.mimread(path)
    assert len(back) == 4 and back[0].shape[:2] == (48, 64)
    assert back[3][10, 60, 0] > 200  # the last frame's bar is red in RGB: BGR converted on the way out
    assert not list(tmp_path.rglob("*.part*"))


def test_mp4_written(tmp_path: Path) -> None:
    try:
        path = write_animation(_frames(), tmp_path / "ep.mp4", fps=5.0)
    except InputError as exc:  # an OpenCV build without an MP4 encoder says so clearly
        pytest.skip(str(exc))
    assert path.stat().st_size > 0


def test_bad_animation_input(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no frames"):
        write_animation([], tmp_path / "x.gif", 5.0)
    with pytest.raises(InputError, match="fps"):
        write_animation(_frames(), tmp_path / "x.gif", 0.0)
    with pytest.raises(InputError, match=".gif or .mp4"):
        write_animation(_frames(), tmp_path / "x.avi", 5.0)
    with pytest.raises(InputError, match="frame 1"):
        write_animation([_frames()[0], np.zeros((10, 10, 3), np.uint8)], tmp_path / "x.gif", 5.0)
    assert not list(tmp_path.iterdir())
