"""The oracle reasoner: a labelled upper bound, NOT a method.

It returns the scenario's ground-truth intent and age group, so runs with it measure what the tiered
controller achieves with perfect intent and age recognition. It is the only reasoner that declares
``reads_ground_truth = True``; the episode loop fills ``ReasonerInput.ground_truth`` for it alone.
"""

from __future__ import annotations

from vpi_sumo.errors import EpisodeError
from vpi_sumo.reasoning.base import Reasoner, ReasonerInput
from vpi_sumo.records import Decision


class OracleReasoner(Reasoner):
    """Upper bound: decides from the ground truth it is given (intent and age group), never from evidence."""

    reads_ground_truth = True

    def decide(self, inp: ReasonerInput) -> Decision:
        truth = inp.ground_truth
        if truth is None:
            # a wiring fault, not a model failure: a silent fallback would corrupt the upper bound
            raise EpisodeError("oracle reasoner was given no ground truth")
        label = "Non-Yielding" if truth.intent == "non_yielding" else "Yielding"
        text = f"ground truth: intent {truth.intent}, age group {truth.age_group}"
        return Decision(
            intent=truth.intent,
            age_group=truth.age_group,
            visual_analysis="oracle: ground truth, no visual evidence used",
            kinematic_analysis="oracle: ground truth, no kinematic evidence used",
            decision_text=label,
            reason=text,
            raw_text=f"DECISION: {label}\nREASON: {text}",
            extras={"oracle": True},
        )
