"""The supervised baselines as closed-loop reasoners (methods ``svm``, ``lstm``, ``capformer``, Table 3).

Each loads the model that ``vpi-sumo train`` saved (``model_dir``: the ``models/`` folder, or the ``--out``
folder holding it) when it is built, so a missing or mismatched file stops the run with an InputError
before any simulation starts. At the trigger it reads only the trajectory buffer (no frame, no ground
truth) and returns the model's decision; these models infer no age, so ``age_group`` is None and the
tiered controller uses its unknown-age default.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, ClassVar

from vpi_sumo.baselines.models import BaselineModel, label_intent, model_class
from vpi_sumo.errors import InputError
from vpi_sumo.reasoning.base import Reasoner, ReasonerInput
from vpi_sumo.records import Decision


def resolve_model_file(model_dir: str | Path, file_name: str) -> Path:
    """``model_dir/file_name``, or ``model_dir/models/file_name`` when given the ``--out`` folder."""
    base = Path(model_dir)
    direct = base / file_name
    nested = base / "models" / file_name
    if not direct.is_file() and nested.is_file():
        return nested
    return direct


class BaselineReasoner(Reasoner):
    """A reasoner around one saved ``BaselineModel``."""

    model_name: ClassVar[str]

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__(config)
        model_dir = config.get("model_dir")
        if not model_dir:
            raise InputError(f"reasoner.{self.model_name}.model_dir: not set (the folder 'vpi-sumo train' "
                             "saved the models in)")
        cls = model_class(self.model_name)
        self.model_file = resolve_model_file(model_dir, cls.file_name())
        self.model: BaselineModel = cls.load(self.model_file)

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {"model_dir": ""}

    def decide(self, inp: ReasonerInput) -> Decision:
        start = time.perf_counter()
        extras: dict[str, Any] = {"model": self.model_name, "model_file": str(self.model_file)}
        try:
            seen, p_non_yielding = self.model.explain(inp.trajectory)
            label = int(self.model.predict([inp.trajectory])[0])
        except (InputError, ValueError, RuntimeError, FloatingPointError) as exc:
            # an unusable buffer must not stop the episode: brake, and say why
            return Decision.conservative(f"{self.model.label} could not score the buffer: {exc}",
                                         latency_s=time.perf_counter() - start, extras=extras)
        intent = label_intent(label)
        decision_text = "Non-Yielding" if intent == "non_yielding" else "Yielding"
        extras.update(p_non_yielding=p_non_yielding, n_states=len(inp.trajectory))
        return Decision(
            intent=intent,
            age_group=None,
            visual_analysis=f"Not used: the {self.model.label} baseline reads only the trajectory buffer.",
            kinematic_analysis=seen,
            decision_text=decision_text,
            reason=(f"{self.model.label} estimates P(non-yielding) = {p_non_yielding:.3f}; "
                    f"its decision rule gives {decision_text}. Age group not inferred."),
            raw_text="",
            latency_s=time.perf_counter() - start,
            extras=extras,
        )


class SvmReasoner(BaselineReasoner):
    model_name = "svm"


class LstmReasoner(BaselineReasoner):
    model_name = "lstm"


class CapformerReasoner(BaselineReasoner):
    model_name = "capformer"
