"""The saved-model file: one ``.npz`` per model holding its arrays and a JSON ``__meta__`` record.

No pickle is involved (``np.load(allow_pickle=False)``), so a model file cannot run code when loaded and
does not depend on the scikit-learn or torch version that wrote it. The meta record names the model kind,
the file format version and the exact feature list; a file whose record does not match what the loading
code expects is rejected with an InputError naming the file, before any simulation starts.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from vpi_sumo.errors import InputError

FORMAT_VERSION = 1
META_KEY = "__meta__"


def save_model_file(path: Path, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Write ``path`` atomically (a temporary file renamed into place, so no half-written model remains)."""
    if META_KEY in arrays:
        raise ValueError(f"array name {META_KEY!r} is reserved")
    record = dict(meta, format=FORMAT_VERSION)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **{META_KEY: np.array(json.dumps(record, sort_keys=True))}, **arrays)
    os.replace(tmp, path)


def load_model_file(path: Path, kind: str,
                    features: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read a model file and check it is a ``kind`` model over ``features``; InputError naming ``path`` if not."""
    if not path.is_file():
        raise InputError(f"{path}: model file not found (train it with 'vpi-sumo train CONFIG --out DIR')")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # a truncated or foreign file: zip, pickle or format errors alike
        raise InputError(f"{path}: not a readable model file ({type(exc).__name__})") from None
    if META_KEY not in arrays:
        raise InputError(f"{path}: not a vpi_sumo model file (no {META_KEY} record)")
    try:
        meta = json.loads(str(arrays.pop(META_KEY)))
    except ValueError:
        raise InputError(f"{path}: model file has an unreadable {META_KEY} record") from None
    if meta.get("format") != FORMAT_VERSION:
        raise InputError(f"{path}: model file format {meta.get('format')!r}, expected {FORMAT_VERSION}")
    if meta.get("kind") != kind:
        raise InputError(f"{path}: holds a '{meta.get('kind')}' model, expected '{kind}'")
    if tuple(meta.get("features", ())) != tuple(features):
        raise InputError(f"{path}: model was trained on other features ({meta.get('features')}); retrain it")
    return meta, arrays


def require_arrays(path: Path, arrays: dict[str, np.ndarray], shapes: dict[str, tuple[int, ...]]) -> None:
    """Check that every named array is present with the expected shape (-1 = any length)."""
    for name, shape in shapes.items():
        if name not in arrays:
            raise InputError(f"{path}: model file lacks the array '{name}'")
        got = arrays[name].shape
        if len(got) != len(shape) or any(s not in (-1, g) for s, g in zip(shape, got, strict=True)):
            raise InputError(f"{path}: array '{name}' has shape {got}, expected {shape}")
