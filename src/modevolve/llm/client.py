"""A thread-safe client for OpenAI-compatible chat completions with retries, budget and cache.

`LLMClient.complete` sends one chat-completions request through the `openai` package (its own
retries off) and retries here, with exponential backoff and deterministic jitter, on 408/409/
429/5xx, timeouts, connection errors and unusable replies (non-JSON body, no choices, empty
answer). 400/401/403/404/422 are not retried. Every failure is an `LLMError` subclass whose
message says what went wrong and how to fix it, and whose `kind` is a short tag to record.

A call that fails after its retries counts toward `max_consecutive_failures` whatever the
failure (no connection, timeout, any HTTP error, a malformed reply), except an empty answer cut
at `max_tokens` (the model answered, verbosely); until a call succeeds again, calls are tried
once, and at the limit the client stops calling the endpoint (`LLMEndpointDown`). Waits between
retries honour Retry-After up to `backoff_max_s`, are announced when long (`LONG_WAIT_S`) and end
at once on `stop()` (Ctrl-C).
"""

from __future__ import annotations

import contextlib
import json
import logging
import random
import re
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any, TypeVar

from modevolve.llm.cache import CacheEntry, LLMCache, LLMCacheError, LLMCacheMiss, request_key
from modevolve.llm.errors import (
    Failure,
    LLMBudgetExceeded,
    LLMEndpointDown,
    LLMInterrupted,
    LLMModelNotFound,
    LLMResponseError,
    classify,
    openai_sdk,
    server_detail,
    snippet,
    with_suffix,
)
from modevolve.llm.settings import ENV_PREFIX, LLMConfigError, LLMError, LLMSettings, redact_url

if TYPE_CHECKING:
    import openai

logger = logging.getLogger(__name__)
#: Long retry waits are announced on this logger (not quieted by the CLI, unlike `logger`).
wait_logger = logging.getLogger("modevolve.llm.wait")
#: A retry wait at least this long (seconds) is announced, so that a run is never silent.
LONG_WAIT_S = 5.0

T = TypeVar("T")
_ROLES = frozenset({"system", "user", "assistant", "tool", "developer"})
_THINK = re.compile(r"<(think|thinking)>(.*?)</\1>", re.DOTALL | re.IGNORECASE)
_OPEN = re.compile(r"<(think|thinking)>", re.IGNORECASE)
_CLOSE = re.compile(r"</(think|thinking)>", re.IGNORECASE)
_NO_KEY = "EMPTY"  # sent when no key is set: local servers ignore it, the SDK requires one


@dataclass(frozen=True)
class LLMReply:
    """One chat completion.

    `text` is the answer with any `<think>` blocks removed and whitespace stripped; `reasoning`
    is the removed thinking plus any `reasoning_content` field; `raw_text` is the content as
    returned. For cached replies `latency_s` and the token counts are those of the original call
    and `attempts` is 0.
    """

    text: str
    reasoning: str
    raw_text: str
    model: str
    prompt_tokens: int
    completion_tokens: int
    latency_s: float
    cached: bool
    attempts: int
    request_key: str
    finish_reason: str | None = None


@dataclass(frozen=True)
class LLMUsage:
    """Running totals of a client; tokens and latency count paid (non-cached) calls only."""

    calls: int = 0
    cached_calls: int = 0
    failed_calls: int = 0
    attempts: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    latency_s: float = 0.0

    @property
    def total_tokens(self) -> int:
        """Prompt plus completion tokens."""
        return self.prompt_tokens + self.completion_tokens


def split_reasoning(content: str) -> tuple[str, str]:
    """Split `<think>…</think>` (or `<thinking>`) blocks off `content`: `(answer, reasoning)`.

    An unclosed opening tag makes the rest reasoning (a truncated thought); a closing tag with no
    opening one (templates that put `<think>` in the prompt) makes everything before it reasoning.
    """
    thoughts = [m.group(2).strip() for m in _THINK.finditer(content)]
    rest = _THINK.sub("", content)
    close = _CLOSE.search(rest)
    if close and not _OPEN.search(rest, 0, close.start()):
        thoughts.insert(0, rest[: close.start()].strip())
        rest = rest[close.end() :]
    opening = _OPEN.search(rest)
    if opening:
        thoughts.append(rest[opening.end() :].strip())
        rest = rest[: opening.start()]
    return rest.strip(), "\n\n".join(t for t in thoughts if t)


#: A parsed reply is a cache entry not yet keyed (`key`, `request` and `latency_s` unset).
_Parsed = CacheEntry


class LLMClient:
    """Calls one endpoint from many threads, within `concurrency`, budget and cache.

    `cache` defaults to an `LLMCache` on `settings.cache_dir` when that is set. `sleep` is the
    function used to wait between retries (tests may record delays with it; by default the wait
    ends at once on `stop()`). `http_client` is an
    optional `httpx` client handed to the `openai` SDK (proxies, custom CAs, or one connection
    pool shared by several clients); its owner closes it, `close()` leaves it open.
    """

    def __init__(
        self,
        settings: LLMSettings,
        cache: LLMCache | None = None,
        *,
        sleep: Callable[[float], None] | None = None,
        http_client: Any | None = None,
    ) -> None:
        if cache is None and settings.cache_dir is not None:
            cache = LLMCache(settings.cache_dir)
        if settings.replay_only and cache is None:
            raise LLMConfigError(
                "replay_only needs a cache: set cache_dir (MODEVOLVE_LLM_CACHE_DIR) to the "
                "folder of the recorded run"
            )
        self.settings = settings
        self.cache = cache
        self._sleep = sleep
        self._http_client = http_client
        self._lock = threading.Lock()
        self._slots = threading.BoundedSemaphore(settings.concurrency)
        self._sdk: openai.OpenAI | None = None
        self._model: str | None = settings.model
        self._started = 0
        self._usage = LLMUsage()
        self._consecutive_failures = 0
        self._down: str | None = None
        self._stop = threading.Event()
        self._in_flight = 0

    def __enter__(self) -> LLMClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"LLMClient(base_url={redact_url(self.settings.effective_base_url)!r}, "
            f"model={self._model!r}, cache={self.cache!r})"
        )

    def close(self) -> None:
        """Close the HTTP connections (the client can still replay from the cache)."""
        with self._lock:
            sdk, self._sdk = self._sdk, None
        if sdk is not None and self._http_client is None:
            sdk.close()

    @property
    def model(self) -> str:
        """The model name: the configured one, else the only model the server lists."""
        if self._model is None:
            self._resolve_model()
        assert self._model is not None
        return self._model

    def stop(self) -> None:
        """Stop (Ctrl-C): retry waits end now and every call from now on raises
        `LLMInterrupted`; requests already sent finish (within `timeout_s`). Thread-safe, and
        safe to call from a signal handler."""
        self._stop.set()

    @property
    def in_flight(self) -> int:
        """Requests sent and not yet answered."""
        with self._lock:
            return self._in_flight

    def usage(self) -> LLMUsage:
        """A snapshot of the running totals."""
        with self._lock:
            return self._usage

    def build_request(
        self,
        messages: Sequence[Mapping[str, Any]],
        *,
        sample: int = 0,
        temperature: float | None = None,
    ) -> dict[str, Any]:
        """The request dict that is both sent (minus `schema`/`sample`) and hashed for the cache."""
        _check_messages(messages)
        if not isinstance(sample, int) or isinstance(sample, bool) or sample < 0:
            raise ValueError(f"sample must be an int >= 0, got {sample!r}")
        temp = self.settings.temperature if temperature is None else float(temperature)
        if not 0.0 <= temp <= 2.0:
            raise ValueError(f"temperature must be within [0, 2], got {temp}")
        return {
            "schema": 1,
            "model": self.model,
            "messages": [dict(m) for m in messages],
            "temperature": float(temp),
            "max_tokens": self.settings.max_tokens,
            "sample": sample,
        }

    def complete(
        self,
        messages: list[dict[str, Any]],
        *,
        sample: int = 0,
        temperature: float | None = None,
    ) -> LLMReply:
        """One chat completion of `messages`; `sample` distinguishes repeated draws.

        Replays from the cache when it holds the request. Raises `LLMCacheMiss` (replay_only),
        `LLMBudgetExceeded`, or another `LLMError` once retries are spent.
        """
        request = self.build_request(messages, sample=sample, temperature=temperature)
        key = request_key(request)
        hit = self._replay(key)
        if hit is not None:
            return hit
        self._check_going()
        self._reserve(key)
        try:
            parsed, attempts, latency = self._fetch(request, key)
        except LLMEndpointDown:
            self._add(failed_calls=1)
            raise
        except LLMResponseError as e:
            self._add(failed_calls=1)
            if e.finish_reason != "length":  # an answer cut at max_tokens: the model's verbosity
                self._count_failure(e)
            raise
        except LLMError as e:
            self._add(failed_calls=1)
            self._count_failure(e)
            raise
        with self._lock:
            self._consecutive_failures = 0
        self._add(calls=1, latency_s=latency)
        reply = _reply(parsed, key, latency_s=latency, cached=False, attempts=attempts)
        self._store(key, request, parsed, latency)
        return reply

    def list_models(self) -> list[str]:
        """The model ids the server lists at `GET {base_url}/models` (retried like `complete`)."""

        def call() -> list[str]:
            raw = self._openai().models.with_raw_response.list()
            return _parse_models(raw.http_response.text)

        models, _ = self._with_retries(call, key="models", what="listing models")
        return models

    # -- internals ---------------------------------------------------------------------------

    def _check_going(self) -> None:
        """Raise `LLMInterrupted` after `stop()`, `LLMEndpointDown` once the endpoint is down."""
        if self._stop.is_set():
            raise LLMInterrupted("stopped (Ctrl-C) before the request was sent")
        with self._lock:
            down = self._down
        if down is not None:
            raise LLMEndpointDown(down)

    def _failing(self) -> bool:
        """Whether the last call failed after all its retries: until a call succeeds, calls try
        once (a broken endpoint is given up in seconds, not `max_consecutive_failures` times
        the full retry schedule)."""
        with self._lock:
            return bool(self.settings.max_consecutive_failures) and self._consecutive_failures > 0

    def _wait(self, delay: float) -> None:
        """Wait `delay` seconds before a retry; `LLMInterrupted` at once on `stop()`."""
        if self._sleep is not None:
            self._sleep(delay)
        elif self._stop.wait(delay):
            raise LLMInterrupted(f"stopped (Ctrl-C) during a {delay:.0f} s wait before a retry")
        if self._stop.is_set():
            raise LLMInterrupted("stopped (Ctrl-C) during a wait before a retry")

    def _count_failure(self, e: LLMError) -> None:
        """Count a call that failed after its retries; raise LLMEndpointDown at the limit."""
        limit = self.settings.max_consecutive_failures
        with self._lock:
            self._consecutive_failures += 1
            n = self._consecutive_failures
            if limit and n >= limit and self._down is None:
                self._down = (
                    f"the LLM endpoint failed {n} calls in a row ({e}); stopped calling it "
                    f"(max_consecutive_failures={limit})"
                )
            down = self._down
        if down is not None:
            raise LLMEndpointDown(down) from e

    def _replay(self, key: str) -> LLMReply | None:
        if self.cache is None:
            return None
        entry = self.cache.get(key)
        if entry is None:
            if self.settings.replay_only:
                why = "corrupt" if self.cache.path_for(key).exists() else "missing"
                raise LLMCacheMiss(
                    f"replay_only is on but the cached reply for request {key} is {why} in "
                    f"{self.cache.directory} (model {self._model!r}); nothing was sent. "
                    f"Point cache_dir at the recorded run's cache, or turn replay_only off "
                    f"({ENV_PREFIX}REPLAY_ONLY=0 or --no-replay-only) to fetch it.",
                    key=key,
                )
            return None
        self._add(cached_calls=1)
        return _reply(entry, key, latency_s=entry.latency_s, cached=True, attempts=0)

    def _store(self, key: str, request: dict[str, Any], parsed: _Parsed, latency: float) -> None:
        if self.cache is None:
            return
        entry = replace(
            parsed,
            key=key,
            request=request,
            latency_s=latency,
            created_at=datetime.now(UTC).isoformat(),
        )
        try:
            self.cache.put(entry)
        except LLMCacheError as e:
            logger.warning("reply %s not cached: %s", key[:12], e)

    def _reserve(self, key: str) -> None:
        s = self.settings
        with self._lock:
            u = self._usage
            if s.budget_calls is not None and self._started >= s.budget_calls:
                raise LLMBudgetExceeded(
                    f"LLM call budget used up: {self._started} of budget_calls={s.budget_calls} "
                    f"paid calls made, request {key[:12]} not sent (cached replies stay free; "
                    f"raise {ENV_PREFIX}BUDGET_CALLS to allow more)"
                )
            if s.budget_tokens is not None and u.total_tokens >= s.budget_tokens:
                raise LLMBudgetExceeded(
                    f"LLM token budget used up: {u.total_tokens} of budget_tokens="
                    f"{s.budget_tokens} tokens spent, request {key[:12]} not sent (raise "
                    f"{ENV_PREFIX}BUDGET_TOKENS to allow more)"
                )
            self._started += 1

    def _add(self, **deltas: float) -> None:
        with self._lock:
            u = self._usage
            self._usage = LLMUsage(
                **{name: getattr(u, name) + deltas.get(name, 0) for name in u.__dataclass_fields__}
            )

    def _openai(self) -> openai.OpenAI:
        with self._lock:
            if self._sdk is None:
                self._sdk = openai_sdk().OpenAI(
                    base_url=self.settings.effective_base_url,
                    api_key=self.settings.api_key_value() or _NO_KEY,
                    timeout=self.settings.timeout_s,
                    max_retries=0,
                    http_client=self._http_client,
                )
            return self._sdk

    def _resolve_model(self) -> None:
        if self.settings.replay_only:
            raise LLMConfigError(
                f"replay_only needs the model name: set model ({ENV_PREFIX}MODEL or --model)"
            )
        models = self.list_models()
        if len(models) != 1:
            listed = ", ".join(models[:20]) or "none"
            raise LLMConfigError(
                f"no model configured and the server lists {len(models)} models ({listed}); "
                f"set model ({ENV_PREFIX}MODEL or --model)"
            )
        logger.info("no model configured; using the server's only model %r", models[0])
        with self._lock:
            self._model = models[0]

    def _fetch(self, request: dict[str, Any], key: str) -> tuple[_Parsed, int, float]:
        body = {k: v for k, v in request.items() if k not in ("schema", "sample")}
        if body["max_tokens"] is None:
            del body["max_tokens"]

        def call() -> tuple[_Parsed, float]:
            t0 = time.monotonic()
            raw = self._openai().chat.completions.with_raw_response.create(**body)
            latency = time.monotonic() - t0
            parsed = _parse_completion(raw.http_response.text, request["model"])
            self._add(
                prompt_tokens=parsed.prompt_tokens, completion_tokens=parsed.completion_tokens
            )
            if not split_reasoning(parsed.raw_text)[0]:
                raise LLMResponseError(
                    _empty_message(parsed, self.settings.max_tokens),
                    finish_reason=parsed.finish_reason,
                )
            return parsed, latency

        (parsed, latency), attempts = self._with_retries(call, key=key, what="chat completion")
        return parsed, attempts, latency

    def _with_retries(self, call: Callable[[], T], *, key: str, what: str) -> tuple[T, int]:
        s = self.settings
        attempts = 1 + s.max_retries
        attempt = 0
        while True:
            attempt += 1
            try:
                with self._slots:
                    self._check_going()
                    self._add(attempts=1)
                    with self._lock:
                        self._in_flight += 1
                    try:
                        return call(), attempt
                    finally:
                        with self._lock:
                            self._in_flight -= 1
            except LLMResponseError as e:
                failure = Failure(e, retryable=True)
            except openai_sdk().APIError as e:
                failure = classify(e, s, self._model)
            failing = self._failing()
            if not failure.retryable or attempt >= attempts or failing:
                err = failure.error
                if failure.retryable and attempts > 1:
                    why = "; the calls before failed too" if attempt < attempts else ""
                    plural = "s" if attempt > 1 else ""
                    err = with_suffix(err, f" (gave up after {attempt} attempt{plural}{why})")
                raise err from failure.error.__cause__
            delay = _backoff(s, key, attempt, failure.retry_after)
            logger.warning(
                "%s %s failed (%s); retry %d/%d in %.2f s",
                what,
                key[:12],
                failure.error,
                attempt,
                s.max_retries,
                delay,
            )
            if delay >= LONG_WAIT_S:
                wait_logger.warning(
                    "%s; waiting %.0f s%s before retry %d/%d (Ctrl-C stops the run)",
                    failure.error,
                    delay,
                    _why_wait(s, failure.retry_after),
                    attempt,
                    s.max_retries,
                )
            self._wait(delay)


def _reply(src: CacheEntry, key: str, *, latency_s: float, cached: bool, attempts: int) -> LLMReply:
    text, think = split_reasoning(src.raw_text)
    return LLMReply(
        text=text,
        reasoning="\n\n".join(r for r in (src.reasoning_content, think) if r),
        raw_text=src.raw_text,
        model=src.model,
        prompt_tokens=src.prompt_tokens,
        completion_tokens=src.completion_tokens,
        latency_s=latency_s,
        cached=cached,
        attempts=attempts,
        request_key=key,
        finish_reason=src.finish_reason,
    )


def _why_wait(s: LLMSettings, retry_after: float | None) -> str:
    """Where a retry's wait comes from, for the line that announces it."""
    if retry_after is None:
        return " (backoff)"
    if retry_after > s.backoff_max_s:
        return f" (Retry-After {retry_after:.0f} s, capped at backoff_max_s={s.backoff_max_s:g})"
    return " (Retry-After)"


def _backoff(s: LLMSettings, key: str, attempt: int, retry_after: float | None) -> float:
    """Delay before retry `attempt`: Retry-After when given (at most `backoff_max_s`), else
    exponential with jitter."""
    if retry_after is not None:
        return min(max(retry_after, 0.0), s.backoff_max_s)
    base = min(s.backoff_max_s, s.backoff_initial_s * s.backoff_factor ** (attempt - 1))
    jitter = random.Random(f"{key}:{attempt}").random()
    return base * (0.5 + 0.5 * jitter)


def _check_messages(messages: Sequence[Mapping[str, Any]]) -> None:
    if not isinstance(messages, Sequence) or isinstance(messages, str) or not messages:
        raise ValueError("messages must be a non-empty list of {'role': ..., 'content': ...}")
    for i, m in enumerate(messages):
        if not isinstance(m, Mapping):
            raise ValueError(f"messages[{i}] must be a dict, got {type(m).__name__}")
        if m.get("role") not in _ROLES:
            raise ValueError(f"messages[{i}]['role'] must be one of {sorted(_ROLES)}")
        if not isinstance(m.get("content"), str):
            raise ValueError(f"messages[{i}]['content'] must be a str")


def _parse_json_body(text: str) -> dict[str, Any]:
    try:
        data = json.loads(text)
    except ValueError:
        hint = " (an HTML page: is base_url the API root, often ending in /v1?)"
        raise LLMResponseError(
            f"the server's reply is not JSON ({len(text)} chars: {snippet(text)!r})"
            + (hint if text.lstrip().startswith("<") else "")
        ) from None
    if not isinstance(data, dict):
        raise LLMResponseError(f"the server's reply is JSON but not an object: {snippet(text)!r}")
    return data


def _parse_completion(text: str, requested_model: str) -> _Parsed:
    """Parse a chat-completions body; raises `LLMResponseError` if it is unusable."""
    data = _parse_json_body(text)
    choices = data.get("choices")
    if not isinstance(choices, list) or not choices:
        if "error" in data:
            raise LLMResponseError(f"the server returned an error: {server_detail(data['error'])}")
        raise LLMResponseError(f"the reply has no choices: {snippet(text)!r}")
    choice = choices[0] if isinstance(choices[0], dict) else {}
    message = choice.get("message")
    if not isinstance(message, dict):
        raise LLMResponseError(f"the reply's first choice has no message: {snippet(text)!r}")
    content = message.get("content")
    if isinstance(content, list):  # content parts
        content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
    if content is not None and not isinstance(content, str):
        raise LLMResponseError(f"the reply's content is not text: {snippet(text)!r}")
    reasoning = message.get("reasoning_content") or message.get("reasoning")
    raw_usage = data.get("usage")
    usage = raw_usage if isinstance(raw_usage, dict) else {}
    model = data.get("model")
    finish = choice.get("finish_reason")
    return CacheEntry(
        key="",
        request={},
        raw_text=content or "",
        reasoning_content=reasoning.strip() if isinstance(reasoning, str) else None,
        model=model if isinstance(model, str) and model else requested_model,
        finish_reason=finish if isinstance(finish, str) else None,
        prompt_tokens=_count(usage.get("prompt_tokens")),
        completion_tokens=_count(usage.get("completion_tokens")),
        latency_s=0.0,
    )


def _parse_models(text: str) -> list[str]:
    data = _parse_json_body(text)
    items = data.get("data")
    if not isinstance(items, list):
        raise LLMResponseError(f"the models list has no 'data' array: {snippet(text)!r}")
    return [i["id"] for i in items if isinstance(i, dict) and isinstance(i.get("id"), str)]


def _count(value: object) -> int:
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else 0


def _empty_message(parsed: _Parsed, max_tokens: int | None) -> str:
    if parsed.finish_reason == "length":
        return (
            f"empty answer: the model stopped at max_tokens={max_tokens} (finish_reason=length),"
            f" probably while reasoning; raise max_tokens"
        )
    return f"empty answer (finish_reason={parsed.finish_reason})"


PREFLIGHT_MESSAGES = [{"role": "user", "content": "Reply with the single word: pong"}]
#: What a probe of the endpoint changes in the settings: nothing cached, replayed or counted.
PROBE_UPDATE: dict[str, Any] = {
    "cache_dir": None,
    "replay_only": False,
    "budget_calls": None,
    "budget_tokens": None,
}


def check_endpoint(settings: LLMSettings, *, timeout_s: float = 15.0) -> None:
    """Before a run: raise an `LLMError` saying what is wrong if the endpoint cannot answer.

    Lists the served models (as `modevolve llm ping` does) and sends one tiny chat completion,
    without retries and within `timeout_s`: the reply must be HTTP 200 with a JSON object whose
    `choices[0].message.content` is text (an answer cut at max_tokens counts: a reasoning model
    thinks past 16 tokens). Nothing is cached or counted against the run's budget.
    """
    probe = settings.model_copy(
        update={
            **PROBE_UPDATE,
            "max_retries": 0,
            "max_consecutive_failures": 0,
            "timeout_s": min(settings.timeout_s, timeout_s),
            "max_tokens": min(settings.max_tokens or 16, 16),
        }
    )
    with LLMClient(probe) as client:
        with contextlib.suppress(LLMModelNotFound, LLMResponseError):
            client.list_models()  # some servers have no usable /models: the chat decides
        try:
            client.complete(PREFLIGHT_MESSAGES, temperature=0.0)
        except LLMResponseError as e:
            if e.finish_reason != "length":  # an answer cut at max_tokens is still an answer
                raise
