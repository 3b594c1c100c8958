"""The vision describer interface: a front-camera image in, the paper's structured description out."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from vpi_sumo.records import Description
from vpi_sumo.registry import Configurable


class VisionDescriber(Configurable, ABC):

    @abstractmethod
    def describe(self, image: np.ndarray) -> Description:
        """Describe a BGR uint8 image. Raises InputError for an unusable image and ModelCallError when a
        model server fails; the reasoning layer turns the latter into the conservative fallback."""

    def close(self) -> None:
        """Release clients."""
