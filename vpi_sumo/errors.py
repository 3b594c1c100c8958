"""Exception types shared by every layer.

`InputError` is the one bad-input error: the CLI prints its message on one line and exits with code 2.
`ModelCallError` is the one error a vision or reasoning backend raises when a model call fails (refused,
timeout, HTTP 5xx, non-JSON, empty or truncated answer); the reasoning layer turns it into the conservative
fallback, never a crash of the sweep.
"""

from __future__ import annotations


class VpiError(Exception):
    """Base class of the project's own errors."""


class InputError(VpiError):
    """Bad user input (config, scenario file, network, image, model file). Message names the field or file."""


class ModelCallError(VpiError):
    """A model server call failed or gave an unusable answer. `kind` is a short machine-readable tag."""

    def __init__(self, message: str, kind: str = "error") -> None:
        super().__init__(message)
        self.kind = kind


class EpisodeError(VpiError):
    """Something failed inside one episode's simulation; the sweep records it and goes on."""
