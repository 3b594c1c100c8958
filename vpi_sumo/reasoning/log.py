"""One JSON-ready record per reasoning call, for ``DIR/decisions.jsonl`` (paper: log every full reasoning
result for post-hoc analysis). The episode loop appends ``json.dumps(decision_record(...))`` per call."""

from __future__ import annotations

from typing import Any

from vpi_sumo.reasoning.base import EpisodeContext
from vpi_sumo.records import Decision

# extras copied under their own names (everything else in extras goes to "details")
_TOP_LEVEL = ("model", "prompt_digest", "reasoning_text", "usage", "cached", "attempts", "finish_reason",
              "error_kind", "vision_age", "reasoner_age", "age_source")


def decision_record(decision: Decision, context: EpisodeContext, *, method: str, backend: str) -> dict[str, Any]:
    extras = dict(decision.extras)
    usage = extras.get("usage") or {}
    record: dict[str, Any] = {
        "scenario": context.scenario_id,
        "method": method,
        "backend": backend,
        "seed": context.seed,
        "t": round(float(context.t), 3),
        "model": extras.get("model", ""),
        "prompt_digest": extras.get("prompt_digest", ""),
        "intent": decision.intent,
        "age_group": decision.age_group,
        "vision_age": extras.get("vision_age"),
        "reasoner_age": extras.get("reasoner_age"),
        "age_source": extras.get("age_source"),
        "fallback": bool(decision.fallback),
        "fallback_reason": decision.fallback_reason,
        "error_kind": extras.get("error_kind", ""),
        "latency_s": round(float(decision.latency_s), 4),
        "cached": bool(extras.get("cached", False)),
        "attempts": extras.get("attempts"),
        "finish_reason": extras.get("finish_reason", ""),
        "prompt_tokens": usage.get("prompt_tokens"),
        "completion_tokens": usage.get("completion_tokens"),
        "reasoning_tokens": usage.get("reasoning_tokens"),
        "cached_tokens": usage.get("cached_tokens"),
        "parsed": {
            "VISUAL_ANALYSIS": decision.visual_analysis,
            "KINEMATIC_ANALYSIS": decision.kinematic_analysis,
            "DECISION": decision.decision_text,
            "REASON": decision.reason,
        },
        "raw_answer": decision.raw_text,
        "reasoning_text": extras.get("reasoning_text") or "",
        "details": {k: v for k, v in extras.items() if k not in _TOP_LEVEL and k not in ("method", "backend")},
    }
    return record
