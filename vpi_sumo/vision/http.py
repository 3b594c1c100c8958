"""An OpenAI-compatible vision-language describer over httpx (paper: Qwen3-VL 8B, at most 256 output tokens).

Works with vLLM, SGLang, llama.cpp ``llama-server`` and Ollama's ``/v1`` endpoint (``api = "openai"``: the PNG
goes as a ``data:image/png;base64,...`` URL in an ``image_url`` content part), and with Ollama's native
``/api/chat`` (``api = "ollama"``: bare base64 in ``messages[].images``). Temperature is always sent (Ollama
otherwise forces 1.0). The API key is read from the environment variable named by ``api_key_env`` and is never
logged or stored in the config.

Every failure raises one typed error, ``ModelCallError``, whose ``kind`` says what happened: ``refused``
(connection refused / unreachable), ``timeout``, ``http_5xx``, ``http_4xx``, ``non_json``, ``bad_shape``,
``empty`` or ``truncated`` (the token budget ran out before any text). Refused, timeout and 5xx are retried
``retries`` times with exponential backoff; the reasoning layer turns the final error into the conservative
fallback.

One description never takes longer than ``deadline_s`` of wall time, retries and backoff included (each
attempt's timeout shrinks to what is left; ``vpi_sumo.calls.post_within``). After ``breaker_failures``
consecutive failed calls the describer stops calling the server for the rest of the run: it raises
``ModelCallError(kind="circuit_open")`` at once (``on_breaker = "fallback"``) or ``ModelServerDown``
(``"stop"``). Both mechanisms are the reasoning client's too: they live on the ground floor, in ``vpi_sumo.calls``.
"""

from __future__ import annotations

import base64
import json
import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from vpi_sumo.calls import CircuitBreaker, check_call_limits, effective_deadline, post_within
from vpi_sumo.description import contract_template, parse_description
from vpi_sumo.errors import InputError, ModelCallError
from vpi_sumo.records import Description
from vpi_sumo.vision.base import VisionDescriber
from vpi_sumo.vision.images import check_image

if TYPE_CHECKING:
    import httpx

DESCRIPTION_PROMPT = (
    "You are the perception module of an automated vehicle. The image is the vehicle's front camera at an urban "
    "intersection. Describe every pedestrian you can see, nearest first, using exactly these lines per "
    'pedestrian (write "Pedestrians: 0" and nothing else if there is none):\n'
    + contract_template()
    + "\nEstimate distances from the image. Answer with these lines only."
)

RETRYABLE = ("refused", "timeout", "http_5xx")


class OpenAIVisionDescriber(VisionDescriber):
    """Describe a frame with a vision-language model behind an OpenAI-compatible (or Ollama) HTTP API."""

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {
            "base_url": "http://127.0.0.1:8000/v1",
            "model": "Qwen/Qwen3-VL-8B-Instruct",
            "api": "openai",  # "openai" (vLLM, SGLang, llama.cpp, Ollama /v1) or "ollama" (native /api/chat)
            "api_key_env": "",  # name of the environment variable holding the key; "" = no key
            "timeout_s": 60.0,
            "max_tokens": 256,
            "temperature": 0.0,
            "retries": 2,
            "backoff_s": 0.5,
            # one description, every retry and backoff included; None = max(60 s, timeout_s)
            "deadline_s": None,
            "breaker_failures": 5,  # consecutive failed calls that open the circuit breaker; 0 = never
            "on_breaker": "fallback",  # "fallback" (fail fast, kind circuit_open) | "stop" (ModelServerDown)
            "prompt": "",  # "" = DESCRIPTION_PROMPT
        }

    def __init__(self, config: dict[str, Any], transport: httpx.BaseTransport | None = None,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        super().__init__(config)
        c = config
        if c["api"] not in ("openai", "ollama"):
            raise InputError(f"servers.vision.api: must be 'openai' or 'ollama', got {c['api']!r}")
        w = "servers.vision"
        check_call_limits(c, w)
        if not str(c["base_url"]).startswith(("http://", "https://")):
            raise InputError("servers.vision.base_url: must start with http:// or https://, "
                             f"got {c['base_url']!r}")
        headers = {"Content-Type": "application/json"}
        if c["api_key_env"]:
            key = os.environ.get(str(c["api_key_env"]))
            if not key:
                raise InputError(f"servers.vision.api_key_env: environment variable {c['api_key_env']} is not set")
            headers["Authorization"] = f"Bearer {key}"
        import httpx  # noqa: PLC0415  (imported on first use: the built-in backends never need it)
        self._client = httpx.Client(timeout=float(c["timeout_s"]), headers=headers, transport=transport)
        self._sleep = sleep
        self.source = f"{c['api']}:{c['model']}"
        self.deadline_s = effective_deadline(c)
        self.breaker = CircuitBreaker("vision", str(c["base_url"]), str(c["model"]), int(c["breaker_failures"]),
                                      str(c["on_breaker"]))

    # ---- request shapes -------------------------------------------------------------------------------------
    def _url(self) -> str:
        base = str(self.config["base_url"]).rstrip("/")
        if self.config["api"] == "ollama":
            if base.endswith("/v1"):
                base = base[:-3]
            return base + "/api/chat"
        return base + "/chat/completions"

    def _payload(self, png_b64: str) -> dict[str, Any]:
        c = self.config
        prompt = c["prompt"] or DESCRIPTION_PROMPT
        if c["api"] == "ollama":
            return {"model": c["model"], "stream": False,
                    "messages": [{"role": "user", "content": prompt, "images": [png_b64]}],
                    "options": {"temperature": float(c["temperature"]), "num_predict": int(c["max_tokens"])}}
        return {"model": c["model"], "max_tokens": int(c["max_tokens"]), "temperature": float(c["temperature"]),
                "messages": [{"role": "user", "content": [
                    {"type": "text", "text": prompt},
                    {"type": "image_url", "image_url": {"url": f"data:image/png;base64,{png_b64}"}}]}]}

    @staticmethod
    def extract_text(api: str, data: Any) -> str:
        """The answer text of a response body; raises ModelCallError for unusable shapes."""
        try:
            if api == "ollama":
                msg = data["message"]
                finish = data.get("done_reason", "stop")
            else:
                choice = data["choices"][0]
                msg = choice["message"]
                finish = choice.get("finish_reason", "stop")
            content = msg.get("content")
        except (KeyError, IndexError, TypeError, AttributeError):
            raise ModelCallError("response has no choices[0].message / message field", kind="bad_shape") from None
        if isinstance(content, list):  # some servers return content parts
            content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
        text = (content or "").strip()
        if not text:
            if finish == "length":
                raise ModelCallError("the token budget ran out before any answer text", kind="truncated")
            raise ModelCallError("empty answer", kind="empty")
        return text

    # ---- the call -------------------------------------------------------------------------------------------
    def _post_once(self, payload: dict[str, Any], budget_s: float | None = None) -> Any:
        import httpx  # noqa: PLC0415  (imported on first use: the built-in backends never need it)
        budget = float(self.config["timeout_s"]) if budget_s is None else budget_s
        try:
            resp = post_within(self._client, self._url(), payload, budget)
        except httpx.TimeoutException as exc:
            raise ModelCallError(f"timeout after {budget:.3g} s ({exc.__class__.__name__})",
                                 kind="timeout") from None
        except httpx.TransportError as exc:
            raise ModelCallError(f"cannot reach {self._url()} ({exc.__class__.__name__})",
                                 kind="refused") from None
        if resp.status_code >= 500:
            raise ModelCallError(f"HTTP {resp.status_code} from the vision server", kind="http_5xx")
        if resp.status_code >= 400:
            raise ModelCallError(f"HTTP {resp.status_code} from the vision server: {resp.text[:200]}",
                                 kind="http_4xx")
        try:
            return resp.json()
        except (json.JSONDecodeError, ValueError):
            raise ModelCallError("the vision server answered with non-JSON", kind="non_json") from None

    def describe(self, image: np.ndarray) -> Description:
        img = check_image(image, "image")
        ok, buf = cv2.imencode(".png", img)
        if not ok:
            raise InputError("image: could not be encoded as PNG")
        payload = self._payload(base64.b64encode(buf.tobytes()).decode("ascii"))
        self.breaker.check()  # raises without a call once the breaker is open
        t0 = time.perf_counter()
        try:
            text = self._call(payload, time.monotonic() + self.deadline_s)
        except ModelCallError as exc:
            self.breaker.record(exc)  # in stop mode, the failure that opens it raises ModelServerDown
            raise
        self.breaker.record(None)
        desc = parse_description(text, source=self.source, latency_s=time.perf_counter() - t0)
        if desc.pedestrians:
            p = desc.pedestrians[0]
            known = sum(bool(v) for v in (p.location, p.proximity, p.orientation, p.gaze, p.posture,
                                          p.gesture, p.demographic))
            desc.confidence = round(known / 7.0, 3)
        return desc

    def _call(self, payload: dict[str, Any], deadline: float) -> str:
        """The answer text within ``deadline``: each attempt gets min(timeout_s, what is left), and a backoff
        that would not leave time for another attempt ends the call with the last error."""
        attempts = int(self.config["retries"]) + 1
        for attempt in range(attempts):
            budget = min(float(self.config["timeout_s"]), deadline - time.monotonic())
            if budget <= 0:
                raise ModelCallError(f"deadline_s={self.deadline_s:g} reached before attempt {attempt + 1}",
                                     kind="deadline")
            try:
                data = self._post_once(payload, budget)
                return self.extract_text(self.config["api"], data)
            except ModelCallError as exc:
                if exc.kind not in RETRYABLE or attempt == attempts - 1:
                    raise
                wait = float(self.config["backoff_s"]) * (2 ** attempt)
                if wait >= deadline - time.monotonic():
                    raise ModelCallError(f"{exc} (deadline_s={self.deadline_s:g} reached after {attempt + 1} "
                                         "attempt(s))", kind=exc.kind) from None
                self._sleep(wait)
        raise AssertionError("unreachable")

    def close(self) -> None:
        self._client.close()
