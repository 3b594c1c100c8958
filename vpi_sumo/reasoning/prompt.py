"""The reasoning prompt (paper Sec. 3.2): role declaration, task instruction, the placeholders
{visual_description}, {kinematic_data}, {few_shot_examples}, and the output schema with the four mandatory
fields VISUAL_ANALYSIS, KINEMATIC_ANALYSIS, DECISION, REASON plus AGE_GROUP.

Templates are versioned files under ``prompts/<version>/``. The chat is laid out with everything fixed first
(system message, then the six exemplar user/assistant pairs) and the scene to decide last, so a server that
caches a shared prompt prefix (llama.cpp, vLLM, SGLang) re-uses the exemplar block across decisions.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

from vpi_sumo.errors import InputError
from vpi_sumo.reasoning.exemplars import Exemplar
from vpi_sumo.reasoning.kinematics import resample

PROMPTS_DIR = Path(__file__).resolve().parent / "prompts"
SAMPLE_PREFIX = "Sample Input (Real-World Reference):"
NO_VISUAL = "Not available (this configuration reasons from the kinematic data only)."
NO_KINEMATIC = "Not available (this configuration reasons from the visual description only)."
NO_PEDESTRIAN_TEXT = "Not available (no description was produced)."

_PLACEHOLDER = re.compile(r"\{(visual_description|kinematic_data|few_shot_examples|count|examples)\}")


@lru_cache(maxsize=32)
def load_template(version: str, name: str) -> str:
    path = PROMPTS_DIR / version / f"{name}.txt"
    if not path.is_file():
        raise InputError(f"prompt_version: no template {path}")
    return path.read_text().rstrip("\n")


def fill(template: str, values: dict[str, str]) -> str:
    """Replace only the known ``{placeholder}`` names (the templates also contain literal JSON braces)."""
    return _PLACEHOLDER.sub(lambda m: values.get(m.group(1), m.group(0)), template)


def render_kinematics(data: dict[str, Any], *, rate_hz: float | None, max_rows: int | None,
                      decimals: int) -> str:
    """The {kinematic_data} text: the log resampled for the prompt, one frame per line, rounded."""
    thinned = resample(data, rate_hz, max_rows)
    rows = [json.dumps({k: round(float(v), decimals) for k, v in frame.items()}, separators=(",", ":"))
            for frame in thinned["frames"]]
    return '{"dt":' + f"{thinned['dt']:g}" + ',"frames":[\n' + ",\n".join(rows) + "\n]}"


def render_input(version: str, visual: str, kinematic: str) -> str:
    return fill(load_template(version, "input"), {"visual_description": visual, "kinematic_data": kinematic})


def build_messages(*, visual: str | None, kinematics: dict[str, Any] | None,
                   exemplars: Sequence[Exemplar] = (), options: dict[str, Any]) -> list[dict[str, str]]:
    """The chat messages for one decision.

    ``visual`` None means the method has no vision input; ``kinematics`` None means it has no kinematic input.
    ``options`` keys: prompt_version, kinematic_rate_hz, max_kinematic_rows, kinematic_decimals,
    exemplar_mode ("chat" = user/assistant pairs, the paper's form; "inline" = inside the system message).
    """
    version = str(options["prompt_version"])
    rate = options.get("kinematic_rate_hz")
    rows = options.get("max_kinematic_rows")
    decimals = int(options.get("kinematic_decimals", 2))

    def kin_text(data: dict[str, Any] | None) -> str:
        return NO_KINEMATIC if data is None else render_kinematics(data, rate_hz=rate, max_rows=rows,
                                                                   decimals=decimals)

    def vis_text(text: str | None) -> str:
        return NO_VISUAL if text is None else (text.strip() or NO_PEDESTRIAN_TEXT)

    # exemplars show the same inputs the method itself gets, so an input the method lacks is absent there too
    pairs = []
    for ex in exemplars:
        ex_visual = vis_text(ex.description if visual is not None else None)
        ex_kin = kin_text(ex.kinematics if kinematics is not None else None)
        pairs.append((SAMPLE_PREFIX + "\n" + render_input(version, ex_visual, ex_kin), ex.annotation))
    mode = options.get("exemplar_mode", "chat")
    if mode not in ("chat", "inline"):
        raise InputError(f"exemplar_mode: must be 'chat' or 'inline', got {mode!r}")
    if not pairs:
        few = load_template(version, "zero_shot")
    elif mode == "chat":
        few = fill(load_template(version, "few_shot_chat"), {"count": str(len(pairs))})
    else:
        body = "\n\n".join(f"{user}\n\nExpected answer:\n{answer}" for user, answer in pairs)
        few = fill(load_template(version, "few_shot_inline"), {"examples": body})
    system = fill(load_template(version, "system"), {"few_shot_examples": few})
    messages = [{"role": "system", "content": system}]
    if mode == "chat":
        for user, answer in pairs:
            messages.append({"role": "user", "content": user})
            messages.append({"role": "assistant", "content": answer})
    messages.append({"role": "user", "content": render_input(version, vis_text(visual), kin_text(kinematics))})
    return messages


def prompt_digest(messages: list[dict[str, str]]) -> str:
    """Short stable digest of the full prompt, for the decision log and cache keys."""
    blob = json.dumps(messages, sort_keys=True, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()[:16]
