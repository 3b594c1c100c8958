"""The OpenAI-compatible reasoning client against the response shapes of vLLM, Ollama and llama.cpp (fixtures),
and every fault the sweep must survive."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import httpx
import pytest
import respx

from vpi_sumo.errors import InputError, ModelCallError
from vpi_sumo.reasoning.client import ReasoningClient, extract_openai
from vpi_sumo.reasoning.parser import parse_answer

FIXTURES = Path(__file__).parent / "fixtures"
BASE = "http://reasoner.test/v1"
URL = BASE + "/chat/completions"
MESSAGES = [{"role": "system", "content": "decide"}, {"role": "user", "content": "scene"}]


def fixture(name: str) -> dict:
    return json.loads((FIXTURES / name).read_text())


def client(**kw) -> ReasoningClient:
    cfg = {"base_url": BASE, "model": "openai/gpt-oss-20b", "retries": 2, "backoff_s": 0.0, "timeout_s": 5.0}
    cfg.update(kw)
    return ReasoningClient(cfg, sleep=lambda s: None)


@pytest.mark.parametrize("name, intent, reasoning_start", [
    ("vllm_gpt_oss.json", "non_yielding", "The pedestrian walks"),
    ("vllm_reasoning_content.json", "yielding", "Standing still"),
    ("ollama_v1_gpt_oss.json", "non_yielding", "Child walking"),
    ("llamacpp_reasoning_content.json", "yielding", "Pedestrian moving parallel"),
])
@respx.mock
def test_reads_answer_and_reasoning_of_each_server_shape(name, intent, reasoning_start):
    respx.post(URL).mock(return_value=httpx.Response(200, json=fixture(name)))
    res = client().complete(MESSAGES)
    assert res.reasoning.startswith(reasoning_start)
    parsed = parse_answer(res.content, res.reasoning)
    assert parsed.ok, parsed.error
    assert parsed.intent == intent
    assert res.finish_reason == "stop"
    assert res.usage["prompt_tokens"] > 0


@respx.mock
def test_vllm_usage_details_are_kept():
    respx.post(URL).mock(return_value=httpx.Response(200, json=fixture("vllm_gpt_oss.json")))
    res = client().complete(MESSAGES)
    assert res.usage == {"prompt_tokens": 9120, "completion_tokens": 141, "total_tokens": 9261,
                         "reasoning_tokens": 58, "cached_tokens": 8704}


@respx.mock
def test_ollama_native_api_chat_shape_and_request():
    route = respx.post("http://ollama.test:11434/api/chat").mock(
        return_value=httpx.Response(200, json=fixture("ollama_native_gpt_oss.json")))
    c = client(base_url="http://ollama.test:11434", api="ollama", model="gpt-oss:20b", reasoning_effort="low")
    res = c.complete(MESSAGES)
    body = json.loads(route.calls[0].request.content)
    assert body["stream"] is False and body["think"] == "low"
    assert body["options"]["temperature"] == 0.0 and body["options"]["num_predict"] == 2048
    assert res.reasoning == "She stopped at the curb after walking."
    assert parse_answer(res.content).intent == "yielding"
    assert res.usage == {"prompt_tokens": 7400, "completion_tokens": 85}


@respx.mock
def test_request_always_sends_temperature_and_effort_and_key(monkeypatch):
    monkeypatch.setenv("VPI_TEST_KEY", "sk-test-123")
    route = respx.post(URL).mock(return_value=httpx.Response(200, json=fixture("vllm_gpt_oss.json")))
    client(api_key_env="VPI_TEST_KEY", reasoning_effort="medium", max_tokens=1500).complete(MESSAGES)
    req = route.calls[0].request
    body = json.loads(req.content)
    assert body["temperature"] == 0.0
    assert body["reasoning_effort"] == "medium"
    assert body["max_tokens"] == 1500
    assert body["messages"] == MESSAGES
    assert req.headers["Authorization"] == "Bearer sk-test-123"


@respx.mock
def test_no_key_header_when_env_unset_and_effort_omitted(monkeypatch):
    monkeypatch.delenv("VPI_REASONING_API_KEY", raising=False)
    route = respx.post(URL).mock(return_value=httpx.Response(200, json=fixture("vllm_gpt_oss.json")))
    client(reasoning_effort=None).complete(MESSAGES)
    req = route.calls[0].request
    assert "Authorization" not in req.headers
    assert "reasoning_effort" not in json.loads(req.content)


@pytest.mark.parametrize("name, kind", [("vllm_gpt_oss_null_content.json", "empty"),
                                        ("vllm_gpt_oss_length.json", "truncated")])
@respx.mock
def test_null_content_and_length_are_invalid(name, kind):
    route = respx.post(URL).mock(return_value=httpx.Response(200, json=fixture(name)))
    with pytest.raises(ModelCallError) as err:
        client().complete(MESSAGES)
    assert err.value.kind == kind
    assert route.call_count == 1  # deterministic at temperature 0: not retried


@respx.mock
def test_5xx_is_retried_then_succeeds():
    route = respx.post(URL).mock(side_effect=[httpx.Response(503, text="busy"), httpx.Response(502),
                                              httpx.Response(200, json=fixture("vllm_gpt_oss.json"))])
    res = client(retries=2).complete(MESSAGES)
    assert route.call_count == 3 and res.attempts == 3


@respx.mock
def test_backoff_doubles_between_retries():
    respx.post(URL).mock(return_value=httpx.Response(500))
    waits: list[float] = []
    c = ReasoningClient({"base_url": BASE, "retries": 3, "backoff_s": 0.5}, sleep=waits.append)
    with pytest.raises(ModelCallError) as err:
        c.complete(MESSAGES)
    assert err.value.kind == "http"
    assert waits == [0.5, 1.0, 2.0]


@pytest.mark.parametrize("effect, kind, calls", [
    (httpx.ConnectError("connection refused"), "refused", 2),
    (httpx.ReadTimeout("timed out"), "timeout", 2),
    (httpx.Response(200, text="<html>proxy error</html>"), "garbage", 2),
    (httpx.Response(200, json=[1, 2]), "garbage", 2),
    # well-formed JSON without choices is the server's answer, not a transport hiccup: not retried
    (httpx.Response(200, json={"object": "error", "message": "no choices"}), "garbage", 1),
])
@respx.mock
def test_faults_raise_model_call_error_after_bounded_retries(effect, kind, calls):
    route = respx.post(URL).mock(side_effect=[effect, effect, effect])
    with pytest.raises(ModelCallError) as err:
        client(retries=1).complete(MESSAGES)
    assert err.value.kind == kind
    assert route.call_count == calls


@respx.mock
def test_400_is_not_retried():
    route = respx.post(URL).mock(return_value=httpx.Response(400, json={"error": "invalid reasoning_effort"}))
    with pytest.raises(ModelCallError) as err:
        client(retries=3).complete(MESSAGES)
    assert route.call_count == 1 and "400" in str(err.value)


@respx.mock
def test_response_cache_makes_rerun_free_and_is_keyed_by_prompt_and_params(tmp_path):
    route = respx.post(URL).mock(return_value=httpx.Response(200, json=fixture("vllm_gpt_oss.json")))
    first = client(cache_dir=str(tmp_path)).complete(MESSAGES)
    again = client(cache_dir=str(tmp_path)).complete(MESSAGES)  # a new client, as in a rerun
    assert route.call_count == 1
    assert not first.cached and again.cached
    assert again.content == first.content and again.latency_s == pytest.approx(first.latency_s)
    client(cache_dir=str(tmp_path), temperature=0.7).complete(MESSAGES)  # other parameters: a miss
    client(cache_dir=str(tmp_path)).complete(MESSAGES + [{"role": "user", "content": "more"}])  # other prompt
    assert route.call_count == 3


@respx.mock
def test_invalid_answer_is_cached_too(tmp_path):
    route = respx.post(URL).mock(return_value=httpx.Response(200, json=fixture("vllm_gpt_oss_length.json")))
    for _ in range(2):
        with pytest.raises(ModelCallError):
            client(cache_dir=str(tmp_path)).complete(MESSAGES)
    assert route.call_count == 1


@respx.mock
def test_damaged_cache_entry_is_a_miss(tmp_path):
    route = respx.post(URL).mock(return_value=httpx.Response(200, json=fixture("vllm_gpt_oss.json")))
    c = client(cache_dir=str(tmp_path))
    c.complete(MESSAGES)
    for f in tmp_path.rglob("*.json"):
        f.write_text("{half")
    assert not c.complete(MESSAGES).cached
    assert route.call_count == 2


def test_concurrency_limit_is_enforced_across_threads():
    state = {"now": 0, "max": 0}
    lock = threading.Lock()
    body = fixture("vllm_gpt_oss.json")

    def handler(request: httpx.Request) -> httpx.Response:
        with lock:
            state["now"] += 1
            state["max"] = max(state["max"], state["now"])
        time.sleep(0.02)
        with lock:
            state["now"] -= 1
        return httpx.Response(200, json=body)

    transport = httpx.MockTransport(handler)
    cfg = {"base_url": "http://limit.test/v1", "max_concurrency": 2, "retries": 0}
    clients = [ReasoningClient(cfg, transport=transport) for _ in range(6)]
    threads = [threading.Thread(target=c.complete, args=(MESSAGES,)) for c in clients]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert state["max"] == 2


@pytest.mark.parametrize("bad, field", [({"nope": 1}, "servers.reasoning.nope"),
                                        ({"api": "grpc"}, "servers.reasoning.api"),
                                        ({"base_url": "localhost:8000"}, "servers.reasoning.base_url"),
                                        ({"timeout_s": -1}, "servers.reasoning.timeout_s")])
def test_bad_server_config_is_input_error(bad, field):
    with pytest.raises(InputError, match=field.replace(".", r"\.")):
        ReasoningClient({"base_url": BASE, **bad})


def test_content_parts_list_is_joined():
    body = {"choices": [{"finish_reason": "stop", "message": {"content": [{"type": "text", "text": "DECISION: "},
                                                                          {"type": "text", "text": "Yielding"}]}}]}
    content, reasoning, finish, _ = extract_openai(body)
    assert content == "DECISION: Yielding" and reasoning == "" and finish == "stop"
