"""Episode animations from rendered frames: GIF (imageio) or MP4 (OpenCV), chosen by the file suffix."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vpi_sumo.errors import InputError


def write_animation(frames: list[np.ndarray], path: Path, fps: float) -> Path:
    """Write BGR uint8 frames (all the same size) to ``path`` (.gif or .mp4); returns the path."""
    path = Path(path)
    if not frames:
        raise InputError(f"{path}: no frames to write")
    if fps <= 0:
        raise InputError(f"fps: must be > 0, got {fps}")
    shape = frames[0].shape
    for i, fr in enumerate(frames):
        if fr.dtype != np.uint8 or fr.ndim != 3 or fr.shape != shape:
            raise InputError(f"{path}: frame {i} has shape {fr.shape} {fr.dtype}, expected {shape} uint8")
    suffix = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part" + path.suffix)  # nothing half-written under the final name
    if suffix == ".gif":
        import imageio.v2 as imageio

        imageio.mimsave(tmp, [cv2.cvtColor(f, cv2.COLOR_BGR2RGB) for f in frames], duration=1.0 / fps, loop=0)
    elif suffix == ".mp4":
        h, w = shape[:2]
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (w, h))
        if not writer.isOpened():
            raise InputError(f"{path}: no MP4 encoder available; write a .gif instead")
        for f in frames:
            writer.write(f)
        writer.release()
    else:
        raise InputError(f"{path}: animation must end in .gif or .mp4")
    tmp.replace(path)
    return path
