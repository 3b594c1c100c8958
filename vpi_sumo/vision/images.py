"""Image input checks shared by the describers and the CLI: one clear InputError naming the file or the size."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vpi_sumo.errors import InputError


def check_image(image: object, where: str = "image", size: tuple[int, int] | None = None) -> np.ndarray:
    """A BGR uint8 H x W x 3 array; ``size`` = (width, height) when the describer needs an exact size."""
    if not isinstance(image, np.ndarray):
        raise InputError(f"{where}: expected a BGR uint8 image array, got {type(image).__name__}")
    if image.size == 0:
        raise InputError(f"{where}: empty image")
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise InputError(f"{where}: expected H x W x 3 uint8 (BGR), got shape {image.shape} {image.dtype}")
    if size is not None and (image.shape[1], image.shape[0]) != tuple(size):
        raise InputError(f"{where}: wrong size {image.shape[1]}x{image.shape[0]}, expected {size[0]}x{size[1]} "
                         "(the front camera's resolution)")
    return image


def read_image(path: Path | str) -> np.ndarray:
    """Read an image file as BGR uint8; unreadable, missing or empty files are an InputError."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: image file not found")
    if p.stat().st_size == 0:
        raise InputError(f"{p}: empty image file")
    data = np.fromfile(str(p), dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"{p}: not a readable image (PNG or JPEG expected)")
    return check_image(image, str(p))
