"""LLMClient against the fake server: answers, retries, errors, budget, concurrency."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest
from fake_server import FakeLLMServer, answer, drop, error, raw, slow

from modevolve.llm import (
    LLMAuthError,
    LLMBadRequest,
    LLMBudgetExceeded,
    LLMClient,
    LLMConfigError,
    LLMConnectionError,
    LLMEndpointDown,
    LLMError,
    LLMInterrupted,
    LLMModelNotFound,
    LLMRateLimited,
    LLMResponseError,
    LLMServerError,
    LLMSettings,
    LLMTimeoutError,
    split_reasoning,
)
from modevolve.llm.errors import describe_connection_error

MSG = [{"role": "system", "content": "You design objectives."}, {"role": "user", "content": "Go"}]
Make = Callable[..., LLMSettings]
MakeClient = Callable[..., LLMClient]


def test_normal_answer(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(answer("  min sum(w * x)  ", prompt_tokens=12, completion_tokens=7))
    with make_client(api_key="sk-test-0123456789") as client:
        reply = client.complete(MSG)
    assert reply.text == "min sum(w * x)"
    assert reply.raw_text == "  min sum(w * x)  "
    assert reply.reasoning == ""
    assert (reply.model, reply.prompt_tokens, reply.completion_tokens) == ("fake-model", 12, 7)
    assert reply.attempts == 1 and not reply.cached and reply.latency_s > 0
    assert len(reply.request_key) == 64
    (req,) = fake_llm.requests
    assert req.body == {
        "model": "fake-model",
        "messages": MSG,
        "temperature": 0.9,
        "max_tokens": 4096,
    }
    assert req.headers["authorization"] == "Bearer sk-test-0123456789"
    u = client.usage()
    assert (u.calls, u.cached_calls, u.attempts, u.total_tokens) == (1, 0, 1, 19)


def test_temperature_override_and_no_max_tokens(fake_llm: FakeLLMServer, make_client: MakeClient):
    with make_client(max_tokens=None) as client:
        client.complete(MSG, temperature=0)
    assert fake_llm.requests[0].body == {"model": "fake-model", "messages": MSG, "temperature": 0.0}


PROSE = """<think>
The user wants an objective. Weigh waiting time against detours.
</think>
Here is my proposal:

```python
def objective(x, w):
    return sum(w[i] * x[i] for i in x)
```
It favours short waits."""


def test_prose_with_think_block_and_code_fence(fake_llm: FakeLLMServer, make_client: MakeClient):
    fake_llm.script(answer(PROSE))
    with make_client() as client:
        reply = client.complete(MSG)
    assert reply.reasoning == "The user wants an objective. Weigh waiting time against detours."
    assert reply.text.startswith("Here is my proposal:\n\n```python\ndef objective(x, w):")
    assert reply.text.endswith("It favours short waits.")
    assert "<think>" not in reply.text and reply.raw_text == PROSE


def test_reasoning_content_field(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(answer("final", reasoning_content="deep thoughts"))
    with make_client() as client:
        reply = client.complete(MSG)
    assert (reply.text, reasoning := reply.reasoning) == ("final", "deep thoughts"), reasoning


@pytest.mark.parametrize(
    ("content", "text", "reasoning"),
    [
        ("plain", "plain", ""),
        ("<think>a</think>b<think>c</think>d", "bd", "a\n\nc"),
        ("<THINKING>x</THINKING> y", "y", "x"),
        ("hidden start</think>answer", "answer", "hidden start"),
        ("answer <think>cut off mid thou", "answer", "cut off mid thou"),
        ("<think>only thinking</think>", "", "only thinking"),
    ],
)
def test_split_reasoning(content: str, text: str, reasoning: str) -> None:
    assert split_reasoning(content) == (text, reasoning)


def test_500_then_success(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(error(500, "boom"), answer("fine"))
    with make_client() as client:
        reply = client.complete(MSG)
    assert reply.text == "fine" and reply.attempts == 2
    assert fake_llm.chat_count == 2
    assert client.usage().attempts == 2 and client.usage().calls == 1


def test_persistent_500_gives_up(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(*[error(503, "overloaded")] * 5)
    with make_client(max_retries=2) as client, pytest.raises(LLMServerError) as info:
        client.complete(MSG)
    assert "HTTP 503" in str(info.value) and "overloaded" in str(info.value)
    assert "gave up after 3 attempts" in str(info.value)
    assert info.value.status == 503 and info.value.kind == "server_error"
    assert fake_llm.chat_count == 3
    assert client.usage().failed_calls == 1


def test_timeout_then_success(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(slow(1.5, "too late"), answer("in time"))  # "too late" = client waited
    with make_client(timeout_s=0.3) as client:
        reply = client.complete(MSG)
    assert reply.text == "in time" and reply.attempts == 2
    assert fake_llm.chat_count == 2


def test_timeout_exhausted(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(slow(1.0), slow(1.0))
    with (
        make_client(timeout_s=0.2, max_retries=1) as client,
        pytest.raises(LLMTimeoutError, match=r"within timeout_s=0.2 s.*gave up after 2"),
    ):
        client.complete(MSG)
    assert fake_llm.chat_count == 2


def test_429_honours_retry_after(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(error(429, "slow down", headers={"Retry-After": "0.2"}), answer("ok"))
    delays: list[float] = []

    def sleep(s: float) -> None:
        delays.append(s)
        time.sleep(s)

    with make_client(backoff_max_s=1.0, sleep=sleep) as client:
        reply = client.complete(MSG)
    assert reply.attempts == 2 and delays == [0.2]


def test_429_retry_after_is_capped(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(*[error(429, "later", headers={"Retry-After": "3600"})] * 2)
    delays: list[float] = []
    with (
        make_client(max_retries=1, sleep=delays.append) as client,
        pytest.raises(LLMRateLimited, match="rate limited"),
    ):
        client.complete(MSG)
    assert delays == [0.05]  # backoff_max_s


@pytest.mark.parametrize(
    ("status", "exc", "needle"),
    [
        (400, LLMBadRequest, "bad request (HTTP 400)"),
        (401, LLMAuthError, "authentication failed (HTTP 401)"),
        (403, LLMAuthError, "permission denied (HTTP 403)"),
        (404, LLMModelNotFound, "not found (HTTP 404)"),
        (422, LLMBadRequest, "HTTP 422"),
    ],
)
def test_client_errors_are_not_retried(
    fake_llm: FakeLLMServer, make_client: MakeClient, status: int, exc: type[LLMError], needle: str
) -> None:
    fake_llm.script(error(status, "nope"), answer("never"))
    with make_client() as client, pytest.raises(exc) as info:
        client.complete(MSG)
    assert needle in str(info.value) and "nope" in str(info.value)
    assert getattr(info.value, "status", None) == status
    assert fake_llm.chat_count == 1


def test_unknown_model_is_model_not_found(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    with (
        make_client(model="no-such-model") as client,
        pytest.raises(LLMModelNotFound, match="`no-such-model` does not exist"),
    ):
        client.complete(MSG)
    assert fake_llm.chat_count == 1


def test_malformed_json_then_success(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(raw(b'{"choices": [{"mess'), answer("good"))
    with make_client() as client:
        assert client.complete(MSG).text == "good"
    assert fake_llm.chat_count == 2


def test_malformed_json_gives_up(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(*[raw(b"<html><body>Bad gateway</body></html>", "text/html")] * 3)
    with (
        make_client(max_retries=2) as client,
        pytest.raises(LLMResponseError, match=r"not JSON.*ending in /v1.*after 3 attempts"),
    ):
        client.complete(MSG)
    assert fake_llm.chat_count == 3


def test_json_without_choices(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(raw(b'{"error": {"message": "model crashed"}}'), raw(b'{"choices": []}'))
    with (
        make_client(max_retries=1) as client,
        pytest.raises(LLMResponseError, match="no choices"),
    ):
        client.complete(MSG)


def test_empty_answer_then_success(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(answer(""), answer(None), answer("<think>hm</think>  "), answer("done"))
    with make_client(max_retries=3) as client:
        reply = client.complete(MSG)
    assert reply.text == "done" and reply.attempts == 4
    assert client.usage().prompt_tokens == 40  # failed attempts' tokens are counted too


def test_empty_answer_gives_up(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(*[answer("", finish_reason="length", reasoning_content="long...")] * 2)
    with (
        make_client(max_retries=1, max_tokens=50) as client,
        pytest.raises(LLMResponseError) as info,
    ):
        client.complete(MSG)
    assert "max_tokens=50" in str(info.value) and info.value.finish_reason == "length"
    assert info.value.kind == "bad_response"


def test_dropped_connection_is_retried(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(drop(), answer("back"))
    with make_client() as client:
        assert client.complete(MSG).text == "back"


def test_server_going_away(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    with make_client(max_retries=2) as client:
        assert client.complete(MSG).text == "ok"
        fake_llm.stop()
        t0 = time.monotonic()
        with pytest.raises(LLMConnectionError) as info:
            client.complete(MSG, sample=1)
    assert time.monotonic() - t0 < 5.0  # bounded retries, tiny backoff
    assert "connection refused" in str(info.value) and "gave up after 3 attempts" in str(info.value)
    assert info.value.kind == "connection"
    assert client.usage().attempts == 4  # 1 good + 3 refused
    assert fake_llm.chat_count == 1


def test_describe_connection_errors() -> None:
    import socket

    def chain(inner: BaseException) -> BaseException:
        try:
            try:
                raise inner
            except BaseException as e:
                raise RuntimeError("wrapped") from e
        except RuntimeError as outer:
            return outer

    url = "http://models.example:8000/v1"
    dns = describe_connection_error(chain(socket.gaierror(-2, "Name unknown")), url)
    assert "cannot resolve host 'models.example'" in dns
    refused = describe_connection_error(chain(ConnectionRefusedError(111, "refused")), url)
    assert "connection refused by models.example:8000" in refused


def test_budget_calls(fake_llm: FakeLLMServer, make_client: MakeClient, tmp_path) -> None:
    with make_client(budget_calls=2, cache_dir=tmp_path) as client:
        client.complete(MSG, sample=0)
        client.complete(MSG, sample=1)
        assert client.complete(MSG, sample=0).cached  # replays are free
        with pytest.raises(LLMBudgetExceeded, match="budget_calls=2") as info:
            client.complete(MSG, sample=2)
    assert info.value.kind == "budget"
    assert fake_llm.chat_count == 2


def test_budget_tokens(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.script(answer("a", prompt_tokens=30, completion_tokens=30), answer("b"))
    with make_client(budget_tokens=50) as client:
        client.complete(MSG)
        with pytest.raises(LLMBudgetExceeded, match="60 of budget_tokens=50"):
            client.complete(MSG, sample=1)
    assert fake_llm.chat_count == 1


def test_concurrency_limit(make_settings: Make, make_client: MakeClient) -> None:
    with FakeLLMServer(default=slow(0.15, "x")) as server:
        settings = make_settings(base_url=server.base_url, concurrency=2)
        with make_client(settings) as client:
            errors: list[BaseException] = []

            def work(i: int) -> None:
                try:
                    client.complete(MSG, sample=i)
                except BaseException as e:
                    errors.append(e)

            threads = [threading.Thread(target=work, args=(i,)) for i in range(6)]
            for t in threads:
                t.start()
            for t in threads:
                t.join(timeout=10)
        assert not errors
        assert server.chat_count == 6
        assert server.max_in_flight == 2
        u = client.usage()
        assert (u.calls, u.prompt_tokens, u.completion_tokens) == (6, 60, 30)


def test_model_resolved_from_server(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    with make_client(model=None) as client:
        assert client.complete(MSG).model == "fake-model"
    assert fake_llm.models_count == 1


def test_model_resolution_needs_one_model(make_client: MakeClient) -> None:
    with FakeLLMServer(models=("a", "b")) as server:
        client = make_client(base_url=server.base_url, model=None)
        with pytest.raises(LLMConfigError, match=r"lists 2 models \(a, b\)"):
            client.complete(MSG)


@pytest.mark.parametrize(
    "messages",
    [[], [{"role": "wizard", "content": "x"}], [{"role": "user", "content": 3}], "hello"],
)
def test_bad_messages(make_client: MakeClient, messages: object) -> None:
    with pytest.raises(ValueError, match="messages"):
        make_client().complete(messages)  # type: ignore[arg-type]


# -- issue 26: every failure counts toward the stop; waits are bounded, announced, interruptible --

BROKEN_REPLIES = [
    error(502),
    error(500),
    error(429),
    error(400),
    raw(b'{"id": "x", "choices": []}'),
    answer(None),  # content: null
    raw(b'{"choices": [{"message": {"content": 5}}]}'),
    raw(b'{"choices": [{"message": {"content": "po'),  # truncated JSON
    raw(b"<html>busy</html>", "text/html"),
    raw(b"[1, 2]"),
]


@pytest.mark.parametrize("step", BROKEN_REPLIES, ids=lambda s: str(s.status) + repr(s.body)[:30])
def test_every_failed_call_counts_toward_the_stop(
    fake_llm: FakeLLMServer, make_client: MakeClient, step
) -> None:
    fake_llm.default = step
    with make_client(max_retries=1, max_consecutive_failures=3) as client:
        for _ in range(3 - 1):
            with pytest.raises(LLMError) as info:
                client.complete(MSG)
            assert not isinstance(info.value, LLMEndpointDown)
        with pytest.raises(LLMEndpointDown, match="failed 3 calls in a row"):
            client.complete(MSG)
        with pytest.raises(LLMEndpointDown):  # nothing more is sent
            client.complete(MSG)
    assert fake_llm.chat_count <= 2 + 1 + 1  # then tried once: the call before failed


def test_after_a_failed_call_calls_are_tried_once_until_one_succeeds(
    fake_llm: FakeLLMServer, make_client: MakeClient
) -> None:
    fake_llm.script(error(502), error(502), error(502), answer("back"), error(502), answer("ok"))
    with make_client(max_retries=1, max_consecutive_failures=3) as client:
        with pytest.raises(LLMServerError, match="gave up after 2 attempts"):
            client.complete(MSG)
        with pytest.raises(LLMServerError, match="gave up after 1 attempt; the calls before"):
            client.complete(MSG)
        assert client.complete(MSG).text == "back"  # a success restores the retries
        reply = client.complete(MSG, sample=1)
    assert reply.text == "ok" and reply.attempts == 2
    assert fake_llm.chat_count == 6


def test_a_success_resets_the_count_and_cut_answers_do_not_count(
    fake_llm: FakeLLMServer, make_client: MakeClient
) -> None:
    cut = answer("<think>long thoughts", finish_reason="length")
    fake_llm.script(error(502), error(502), answer("ok"), error(502), error(502), cut, cut, cut)
    with make_client(max_retries=0, max_consecutive_failures=3) as client:
        for expected in (LLMServerError, LLMServerError, None, LLMServerError, LLMServerError):
            if expected is None:
                assert client.complete(MSG).text == "ok"
                continue
            with pytest.raises(expected):
                client.complete(MSG)
        for _ in range(3):  # the model answered, verbosely: not an endpoint failure
            with pytest.raises(LLMResponseError, match="max_tokens"):
                client.complete(MSG)


@pytest.mark.parametrize(
    "value", ["nan", "inf", "-inf", "-5", "1e999", "soon", "Fri, 31 Dec 9999 23:59:59 GMT"]
)
def test_absurd_retry_after_is_bounded(
    fake_llm: FakeLLMServer, make_client: MakeClient, value: str
) -> None:
    fake_llm.script(error(429, headers={"Retry-After": value}), answer("ok"))
    delays: list[float] = []
    with make_client(max_retries=1, sleep=delays.append) as client:
        assert client.complete(MSG).text == "ok"
    assert len(delays) == 1 and 0.0 <= delays[0] <= 0.05  # backoff_max_s of make_settings


def test_long_retry_after_is_honoured_up_to_backoff_max_and_announced(
    fake_llm: FakeLLMServer, make_client: MakeClient, caplog: pytest.LogCaptureFixture
) -> None:
    later = error(429, headers={"Retry-After": "600"})
    fake_llm.script(later, answer("ok"), later, answer("ok"))
    delays: list[float] = []
    with caplog.at_level("WARNING", logger="modevolve.llm.wait"):
        with make_client(backoff_max_s=600.0, sleep=delays.append) as client:
            client.complete(MSG)
        with make_client(backoff_max_s=30.0, sleep=delays.append) as client:
            client.complete(MSG)
    assert delays == [600.0, 30.0]
    lines = [r.getMessage() for r in caplog.records if r.name == "modevolve.llm.wait"]
    assert "HTTP 429" in lines[0] and "waiting 600 s (Retry-After) before retry 1/2" in lines[0]
    assert "waiting 30 s (Retry-After 600 s, capped at backoff_max_s=30)" in lines[1]


def test_stop_ends_a_retry_wait_at_once(fake_llm: FakeLLMServer, make_client: MakeClient) -> None:
    fake_llm.default = error(429, headers={"Retry-After": "600"})
    client = make_client(backoff_max_s=600.0)
    outcome: list[BaseException] = []

    def call() -> None:
        try:
            client.complete(MSG)
        except BaseException as e:  # the test inspects what the thread raised
            outcome.append(e)

    worker = threading.Thread(target=call, daemon=True)
    worker.start()
    deadline = time.monotonic() + 10
    while fake_llm.chat_count < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)  # now in its 600 s wait
    t0 = time.monotonic()
    client.stop()
    worker.join(5)
    assert not worker.is_alive() and time.monotonic() - t0 < 1.0
    assert isinstance(outcome[0], LLMInterrupted) and isinstance(outcome[0], KeyboardInterrupt)
    with pytest.raises(LLMInterrupted):  # nothing more is sent
        client.complete(MSG)
    assert fake_llm.chat_count == 1
