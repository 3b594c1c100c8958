"""The reasoner interface: what the episode loop hands a reasoner at the trigger, and what it gets back.

Honesty is structural: ``ReasonerInput.ground_truth`` is filled only for a reasoner whose class declares
``reads_ground_truth = True`` (the ``oracle``, a labelled upper bound). Every other reasoner sees the frame
(if it asks for one), the vision description (if its method has a describer) and the trajectory buffer.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vpi_sumo.records import AgeGroup, Decision, Description, Intent, TrajectoryBuffer
from vpi_sumo.registry import Configurable


@dataclass(frozen=True)
class GroundTruth:
    """The scenario's truth. Only the oracle ever receives it."""

    intent: Intent
    age_group: AgeGroup


@dataclass(frozen=True)
class EpisodeContext:
    """Who is asking (for logs and caches), never evidence for the decision."""

    scenario_id: str
    method: str
    seed: int
    t: float = 0.0


@dataclass(frozen=True)
class ReasonerInput:
    trajectory: TrajectoryBuffer
    context: EpisodeContext
    frame: np.ndarray | None = None  # BGR uint8, 720 x 1280 x 3, the front camera at the trigger
    description: Description | None = None
    ground_truth: GroundTruth | None = None
    # the describer raised ModelCallError: description is None and this holds the error text; reasoners that
    # use vision then apply the conservative fallback
    vision_error: str | None = None


class Reasoner(Configurable, ABC):
    """Decides once per trigger whether the pedestrian will yield, and infers the age group."""

    #: True only for the oracle: the loop then passes ground truth.
    reads_ground_truth: ClassVar[bool] = False
    #: True when the reasoner wants the front-camera frame itself (not just a description).
    needs_frame: ClassVar[bool] = False


    @abstractmethod
    def decide(self, inp: ReasonerInput) -> Decision:
        """Return a Decision; never raise for a bad model answer (use Decision.conservative)."""

    def close(self) -> None:
        """Release clients, files, servers."""
