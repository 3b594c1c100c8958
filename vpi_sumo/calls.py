"""Bounded calls to a model server, shared by the reasoning and the vision clients (the two layers may not
import each other): the number checks of a client's limits, one wall-clock deadline per call, a POST that returns
within its budget whatever the server does, and the circuit breaker (docs/reasoning.md, "Deadlines and the
circuit breaker")."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import httpx

from vpi_sumo.errors import InputError, ModelCallError, ModelServerDown

#: the deadline when ``deadline_s`` is not set: this, or ``timeout_s`` when that is longer (so one attempt is
#: never cut short by a default the user did not choose)
DEFAULT_DEADLINE_S = 60.0
BREAKER_MODES = ("fallback", "stop")
#: failure kinds that say "the server is not serving" and count toward the breaker (reasoning and vision kinds);
#: an empty or truncated answer means the server answered, so it does not count (and resets the count)
BREAKER_KINDS = frozenset({"timeout", "refused", "http", "garbage", "http_5xx", "http_4xx", "non_json",
                           "bad_shape", "deadline"})


def check_number(value: Any, where: str, *, minimum: float = 0.0, strict: bool = False,
                 integer: bool = False) -> None:
    """InputError naming ``where`` unless ``value`` is a finite number (an integer if asked) ``>`` (strict) or
    ``>=`` ``minimum``. Booleans, NaN and infinities are rejected."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and integer:
        ok = float(value).is_integer()
    if ok:
        ok = value > minimum if strict else value >= minimum
    if not ok:
        what = "an integer" if integer else "a finite number"
        raise InputError(f"{where}: must be {what} {'>' if strict else '>='} {minimum:g}, got {value!r}")


def check_call_limits(cfg: dict[str, Any], where: str) -> None:
    """The fields every model client shares: timeout, deadline, retries, backoff, tokens, temperature and the
    breaker (validated in place; ``where`` is e.g. ``servers.reasoning``)."""
    check_number(cfg["timeout_s"], f"{where}.timeout_s", strict=True)
    if cfg["deadline_s"] is not None:
        check_number(cfg["deadline_s"], f"{where}.deadline_s", strict=True)
    check_number(cfg["backoff_s"], f"{where}.backoff_s")
    check_number(cfg["retries"], f"{where}.retries", integer=True)
    check_number(cfg["max_tokens"], f"{where}.max_tokens", minimum=1, integer=True)
    check_number(cfg["temperature"], f"{where}.temperature")
    check_number(cfg["breaker_failures"], f"{where}.breaker_failures", integer=True)
    if cfg["on_breaker"] not in BREAKER_MODES:
        raise InputError(f"{where}.on_breaker: must be 'fallback' or 'stop', got {cfg['on_breaker']!r}")


def effective_deadline(cfg: dict[str, Any]) -> float:
    """The wall-clock budget of one call in seconds (see ``DEFAULT_DEADLINE_S``)."""
    if cfg.get("deadline_s") is not None:
        return float(cfg["deadline_s"])
    return max(DEFAULT_DEADLINE_S, float(cfg["timeout_s"]))


class Deadline:
    """The wall-clock end of one call (retries and backoff included)."""

    def __init__(self, seconds: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.seconds = float(seconds)
        self._clock = clock
        self.end = clock() + self.seconds

    def remaining(self) -> float:
        return max(0.0, self.end - self._clock())


def post_within(http: httpx.Client, url: str, body: dict[str, Any], budget_s: float,
                slot: threading.Semaphore | None = None) -> httpx.Response:
    """One POST that returns or raises within ``budget_s`` seconds of wall time, whatever the server does.

    httpx's timeouts bound each phase (connect, each read, ...) but not the whole request: a server that
    trickles bytes, or a name lookup that stalls, can outlast them. So the request runs in a daemon thread with
    every httpx timeout set to ``budget_s`` and the caller waits at most ``budget_s`` for it; a request still
    running then is abandoned (it ends on its own httpx timeout) and this raises ``httpx.ReadTimeout``.
    ``slot`` (a concurrency semaphore) is acquired within the same budget and released when the request ends."""
    import httpx  # noqa: PLC0415  (imported on first use: the built-in backends never need it)

    t0 = time.monotonic()
    if slot is not None and not slot.acquire(timeout=max(0.0, budget_s)):
        raise httpx.PoolTimeout(f"no free request slot within {budget_s:.3g} s")
    left = max(1e-3, budget_s - (time.monotonic() - t0))
    box: dict[str, Any] = {}
    done = threading.Event()

    def run() -> None:
        try:
            box["response"] = http.post(url, json=body, timeout=httpx.Timeout(left))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            box["error"] = exc
        finally:
            if slot is not None:
                slot.release()
            done.set()

    threading.Thread(target=run, name="vpi-model-call", daemon=True).start()
    if not done.wait(left):
        raise httpx.ReadTimeout(f"no complete answer within {budget_s:.3g} s")
    if "error" in box:
        raise box["error"]
    return box["response"]


class CircuitBreaker:
    """Consecutive failed calls of one client (per process: each sweep worker holds its own clients).

    ``record(error)`` after every call that reached for the server: a failure of a kind in ``BREAKER_KINDS``
    counts, anything else (a usable, empty or truncated answer) resets the count. At ``threshold`` consecutive
    failures the breaker opens for the rest of the run: ``check()`` then raises at once, without a call —
    ``ModelCallError(kind="circuit_open")`` in ``fallback`` mode, ``ModelServerDown`` in ``stop`` mode (which
    ``record`` also raises at the failure that opens it). ``threshold = 0``: never opens."""

    def __init__(self, role: str, base_url: str, model: str, threshold: int, mode: str) -> None:
        self.role, self.base_url, self.model = role, base_url, model
        self.threshold, self.mode = int(threshold), mode
        self.failures = 0
        self.is_open = False
        self.last_kind = ""
        self.last_error = ""
        self._lock = threading.Lock()

    def _down(self) -> ModelServerDown:
        return ModelServerDown(role=self.role, base_url=self.base_url, model=self.model, failures=self.failures,
                               last_kind=self.last_kind, last_error=self.last_error)

    def check(self) -> None:
        if not self.is_open:
            return
        if self.mode == "stop":
            raise self._down()
        raise ModelCallError(
            f"circuit open: {self.failures} consecutive failed calls to the {self.role} server "
            f"{self.base_url} ({self.model}), last {self.last_kind}: {self.last_error[:160]}; "
            "no further calls this run", kind="circuit_open")

    def record(self, error: ModelCallError | None) -> None:
        with self._lock:
            if error is None or error.kind not in BREAKER_KINDS:
                if not self.is_open:
                    self.failures = 0
                return
            self.failures += 1
            self.last_kind, self.last_error = error.kind, str(error)
            if self.threshold and self.failures >= self.threshold:
                self.is_open = True
        if self.is_open and self.mode == "stop":
            raise self._down() from error
