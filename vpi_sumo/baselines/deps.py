"""Lazy imports of the ``[baselines]`` extra, so the rest of the package imports without it."""

from __future__ import annotations

import importlib
from types import ModuleType

from vpi_sumo.errors import InputError

_HINT = "install it with: pip install 'vpi_sumo[baselines]'"


def require(module: str, what: str) -> ModuleType:
    """Import ``module`` or raise a one-line InputError saying which extra provides it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(f"{what} needs the '{module}' package, which is not installed; {_HINT}") from None


def torch(threads: int | None = None) -> ModuleType:
    """``torch``, with its intra-op thread count set when ``threads`` is given (the CPU is shared)."""
    mod = require("torch", "the BiLSTM and CAPformer baselines")
    if threads is not None and threads > 0:
        mod.set_num_threads(int(threads))
    return mod


def sklearn_svm() -> ModuleType:
    return require("sklearn.svm", "the SVM baseline")
