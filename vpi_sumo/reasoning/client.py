"""OpenAI-compatible chat client for reasoning models (GPT-OSS class) on vLLM, Ollama, llama.cpp or SGLang.

What it takes care of (see docs/reasoning.md):
- temperature is always sent (Ollama otherwise forces 1.0); ``reasoning_effort`` is sent when set;
- the chain of thought is read from ``message.reasoning`` (vLLM, Ollama /v1), ``reasoning_content``
  (llama.cpp, older vLLM) or ``thinking`` (Ollama native ``/api/chat``, selected by ``api = "ollama"``);
- ``finish_reason == "length"`` or empty content is an invalid answer (a thinking model that used up its
  ``max_tokens`` before answering), raised as ``ModelCallError`` and never retried at temperature 0;
- timeout, bounded retries with exponential backoff on connection errors, timeouts, 429 and 5xx;
- at most ``max_concurrency`` requests in flight per server (shared by all clients in the process);
- the API key comes from the environment variable named by ``api_key_env``;
- an on-disk response cache keyed by (model, full prompt, parameters): a rerun is reproducible and makes no
  model call.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from vpi_sumo.errors import InputError, ModelCallError


def default_server_config() -> dict[str, Any]:
    return {
        "base_url": "http://127.0.0.1:8000/v1",
        "model": "openai/gpt-oss-20b",
        "api": "openai",  # "openai" (/chat/completions) | "ollama" (native /api/chat)
        "api_key_env": "VPI_REASONING_API_KEY",
        "timeout_s": 120.0,
        # the paper allows 500 visible tokens; a thinking model spends more before the answer starts
        "max_tokens": 2048,
        "temperature": 0.0,
        "reasoning_effort": "low",  # None = do not send
        "retries": 2,
        "backoff_s": 1.0,
        "max_concurrency": 4,
        "cache_dir": None,  # a folder for the response cache; None = no cache
        "extra_body": {},  # merged into the request body as is (e.g. {"seed": 0})
    }


@dataclass
class ChatResult:
    content: str
    reasoning: str
    finish_reason: str
    model: str
    usage: dict[str, int] = field(default_factory=dict)
    latency_s: float = 0.0  # of the original call (also when served from the cache)
    cached: bool = False
    attempts: int = 1


_SEMAPHORES: dict[str, threading.BoundedSemaphore] = {}
_SEM_LOCK = threading.Lock()


def _semaphore(key: str, size: int) -> threading.BoundedSemaphore:
    with _SEM_LOCK:
        if key not in _SEMAPHORES:
            _SEMAPHORES[key] = threading.BoundedSemaphore(max(1, size))
        return _SEMAPHORES[key]


def _text(value: Any) -> str:
    """Message content may be a string, null, or a list of content parts."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, list):
        return "".join(p.get("text", "") if isinstance(p, dict) else str(p) for p in value)
    return str(value)


def extract_openai(body: dict[str, Any]) -> tuple[str, str, str, dict[str, int]]:
    """(content, reasoning, finish_reason, usage) from a /chat/completions response; ModelCallError if the
    shape is not one."""
    try:
        choice = body["choices"][0]
        msg = choice.get("message") or {}
    except (KeyError, IndexError, TypeError, AttributeError):
        raise ModelCallError(f"response has no choices[0].message: {str(body)[:200]}", kind="garbage") from None
    reasoning = _text(msg.get("reasoning") or msg.get("reasoning_content") or msg.get("thinking"))
    usage_in = body.get("usage") or {}
    usage = {k: int(usage_in[k]) for k in ("prompt_tokens", "completion_tokens", "total_tokens")
             if isinstance(usage_in.get(k), int)}
    details = usage_in.get("completion_tokens_details") or {}
    if isinstance(details, dict) and isinstance(details.get("reasoning_tokens"), int):
        usage["reasoning_tokens"] = details["reasoning_tokens"]
    pdetails = usage_in.get("prompt_tokens_details") or {}
    if isinstance(pdetails, dict) and isinstance(pdetails.get("cached_tokens"), int):
        usage["cached_tokens"] = pdetails["cached_tokens"]
    return _text(msg.get("content")), reasoning, str(choice.get("finish_reason") or ""), usage


def extract_ollama(body: dict[str, Any]) -> tuple[str, str, str, dict[str, int]]:
    """The same from Ollama's native /api/chat (non-streaming)."""
    msg = body.get("message")
    if not isinstance(msg, dict):
        raise ModelCallError(f"response has no message: {str(body)[:200]}", kind="garbage")
    usage = {}
    if isinstance(body.get("prompt_eval_count"), int):
        usage["prompt_tokens"] = body["prompt_eval_count"]
    if isinstance(body.get("eval_count"), int):
        usage["completion_tokens"] = body["eval_count"]
    return _text(msg.get("content")), _text(msg.get("thinking")), str(body.get("done_reason") or ""), usage


def check_server_config(server: dict[str, Any], where: str = "servers.reasoning") -> dict[str, Any]:
    """The defaults merged with ``server``, validated: an unknown key or a bad value is an InputError naming
    ``where.key``. Cheap and side-effect free, so a config loader can call it before any simulation."""
    cfg = default_server_config()
    for key, value in server.items():
        if key not in cfg:
            raise InputError(f"{where}.{key}: unknown key (known: {', '.join(sorted(cfg))})")
        cfg[key] = value
    if cfg["api"] not in ("openai", "ollama"):
        raise InputError(f"{where}.api: must be 'openai' or 'ollama', got {cfg['api']!r}")
    if not str(cfg["base_url"]).startswith(("http://", "https://")):
        raise InputError(f"{where}.base_url: not an http(s) URL: {cfg['base_url']!r}")
    for key in ("timeout_s", "max_tokens", "retries", "max_concurrency", "backoff_s"):
        if isinstance(cfg[key], bool) or not isinstance(cfg[key], (int, float)) or cfg[key] < 0:
            raise InputError(f"{where}.{key}: must be a non-negative number, got {cfg[key]!r}")
    if not isinstance(cfg["extra_body"], dict):
        raise InputError(f"{where}.extra_body: must be a table")
    return cfg


class ReasoningClient:
    """One server endpoint. ``complete(messages)`` returns a usable ChatResult or raises ModelCallError."""

    def __init__(self, server: dict[str, Any], *, transport: httpx.BaseTransport | None = None,
                 sleep: Any = time.sleep) -> None:
        cfg = check_server_config(server)
        self.cfg = cfg
        self._sleep = sleep
        headers = {"Content-Type": "application/json"}
        key_env = cfg.get("api_key_env")
        if key_env and os.environ.get(str(key_env)):
            headers["Authorization"] = f"Bearer {os.environ[str(key_env)]}"
        self._http = httpx.Client(timeout=float(cfg["timeout_s"]), headers=headers, transport=transport)
        self._sem = _semaphore(str(cfg["base_url"]), int(cfg["max_concurrency"]))
        self.cache_dir = Path(cfg["cache_dir"]) if cfg["cache_dir"] else None

    @property
    def model(self) -> str:
        return str(self.cfg["model"])

    def request_body(self, messages: list[dict[str, Any]]) -> dict[str, Any]:
        cfg = self.cfg
        if cfg["api"] == "ollama":
            body: dict[str, Any] = {
                "model": cfg["model"], "messages": messages, "stream": False,
                "options": {"temperature": float(cfg["temperature"]), "num_predict": int(cfg["max_tokens"])},
            }
            if cfg["reasoning_effort"]:
                body["think"] = cfg["reasoning_effort"]
        else:
            body = {"model": cfg["model"], "messages": messages, "temperature": float(cfg["temperature"]),
                    "max_tokens": int(cfg["max_tokens"])}
            if cfg["reasoning_effort"]:
                body["reasoning_effort"] = cfg["reasoning_effort"]
        body.update(cfg.get("extra_body") or {})
        return body

    def cache_key(self, body: dict[str, Any]) -> str:
        """Keyed by the whole request body: model, full prompt and every sampling parameter."""
        blob = json.dumps({"api": self.cfg["api"], "body": body}, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()

    def _url(self) -> str:
        base = str(self.cfg["base_url"]).rstrip("/")
        return base + ("/api/chat" if self.cfg["api"] == "ollama" else "/chat/completions")

    def _post(self, body: dict[str, Any]) -> tuple[dict[str, Any], int]:
        retries = int(self.cfg["retries"])
        last: ModelCallError | None = None
        for attempt in range(retries + 1):
            if attempt:
                self._sleep(float(self.cfg["backoff_s"]) * 2 ** (attempt - 1))
            try:
                with self._sem:
                    resp = self._http.post(self._url(), json=body)
            except httpx.TimeoutException as exc:
                last = ModelCallError(f"timeout after {self.cfg['timeout_s']} s ({exc})", kind="timeout")
                continue
            except httpx.TransportError as exc:
                last = ModelCallError(f"cannot reach {self.cfg['base_url']}: {exc}", kind="refused")
                continue
            if resp.status_code == 429 or resp.status_code >= 500:
                last = ModelCallError(f"HTTP {resp.status_code}: {resp.text[:200]}", kind="http")
                continue
            if resp.status_code >= 400:
                # a bad request does not get better by retrying
                raise ModelCallError(f"HTTP {resp.status_code}: {resp.text[:200]}", kind="http")
            try:
                data = resp.json()
            except (json.JSONDecodeError, ValueError):
                last = ModelCallError(f"non-JSON response: {resp.text[:200]!r}", kind="garbage")
                continue
            if not isinstance(data, dict):
                last = ModelCallError(f"unexpected JSON: {str(data)[:200]}", kind="garbage")
                continue
            return data, attempt + 1
        assert last is not None
        raise last

    def complete(self, messages: list[dict[str, Any]]) -> ChatResult:
        body = self.request_body(messages)
        key = self.cache_key(body)
        cached = self._cache_read(key)
        if cached is not None:
            data, latency, attempts, from_cache = cached["response"], float(cached["latency_s"]), 1, True
        else:
            t0 = time.perf_counter()
            data, attempts = self._post(body)
            latency, from_cache = time.perf_counter() - t0, False
        extract = extract_ollama if self.cfg["api"] == "ollama" else extract_openai
        content, reasoning, finish, usage = extract(data)
        if not from_cache:
            # cached before the content checks: at temperature 0 a truncated or empty answer is what this
            # prompt gives, and a rerun should reproduce it without a model call
            self._cache_write(key, {"response": data, "latency_s": latency})
        result = ChatResult(content=content, reasoning=reasoning, finish_reason=finish,
                            model=str(data.get("model") or self.model), usage=usage, latency_s=latency,
                            cached=from_cache, attempts=attempts)
        error = None
        if finish == "length":
            error = ModelCallError(f"answer truncated (finish_reason=length, max_tokens={self.cfg['max_tokens']});"
                                   " raise max_tokens for a thinking model", kind="truncated")
        elif not content.strip():
            error = ModelCallError("empty answer content" + (" (only reasoning returned)" if reasoning else ""),
                                   kind="empty")
        if error is not None:
            error.result = result  # type: ignore[attr-defined]  # what did arrive, for the decision log
            raise error
        return result

    # -- on-disk cache: one JSON file per key, written atomically so parallel workers never see half a file
    def _cache_path(self, key: str) -> Path | None:
        return None if self.cache_dir is None else self.cache_dir / key[:2] / f"{key}.json"

    def _cache_read(self, key: str) -> dict[str, Any] | None:
        path = self._cache_path(key)
        if path is None or not path.is_file():
            return None
        try:
            return json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            return None  # a damaged entry is a miss, never a crash

    def _cache_write(self, key: str, entry: dict[str, Any]) -> None:
        path = self._cache_path(key)
        if path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
        tmp.write_text(json.dumps(entry))
        os.replace(tmp, path)

    def close(self) -> None:
        self._http.close()
