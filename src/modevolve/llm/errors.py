"""The errors of the LLM client and how `openai`'s exceptions map onto them.

Every failure is an `LLMError` subclass whose message says what went wrong and how to fix it, and
whose `kind` is a short tag to record; `classify` decides which ones the client retries.
"""

from __future__ import annotations

import email.utils
import json
import math
import socket
import ssl
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

from modevolve.errors import RunStopped
from modevolve.llm.settings import ENV_PREFIX, LLMError, LLMSettings, redact_url

if TYPE_CHECKING:
    import openai

_RETRY_STATUS = frozenset({408, 409, 425, 429, 500, 502, 503, 504})


class LLMConnectionError(LLMError, ConnectionError):
    """The endpoint could not be reached (refused, DNS, reset, TLS) after the allowed retries."""

    kind = "connection"


class LLMTimeoutError(LLMConnectionError, TimeoutError):
    """The endpoint did not answer within `timeout_s` after the allowed retries."""

    kind = "timeout"


class LLMEndpointDown(RunStopped, LLMConnectionError):
    """`max_consecutive_failures` calls in a row could not reach the endpoint: the run stops
    (resumably) instead of recording every further answer as a failure."""

    kind = "endpoint_down"


class LLMHTTPError(LLMError):
    """The endpoint answered with an HTTP error status."""

    kind = "http"

    def __init__(self, message: str, *, status: int) -> None:
        super().__init__(message)
        self.status = status


class LLMAuthError(LLMHTTPError):
    """401/403: the API key is missing, wrong, or not allowed this model."""

    kind = "auth"


class LLMModelNotFound(LLMHTTPError):
    """404: the model (or the API path under base_url) does not exist on the server."""

    kind = "model_not_found"


class LLMBadRequest(LLMHTTPError, ValueError):
    """400/422 or another non-retryable 4xx: the server refused the request as sent."""

    kind = "bad_request"


class LLMRateLimited(LLMHTTPError):
    """429 after the allowed retries."""

    kind = "rate_limited"


class LLMServerError(LLMHTTPError):
    """5xx (or 408/409) after the allowed retries."""

    kind = "server_error"


class LLMResponseError(LLMError):
    """The reply is unusable: not JSON, no choices, or an empty answer."""

    kind = "bad_response"

    def __init__(self, message: str, *, finish_reason: str | None = None) -> None:
        super().__init__(message)
        self.finish_reason = finish_reason


class LLMInterrupted(KeyboardInterrupt):
    """`LLMClient.stop()` was called (Ctrl-C): a retry's wait ended early and nothing more is
    sent. A `KeyboardInterrupt`, so that no handler of ordinary errors records it as a failed
    answer: the individual it interrupted is not finished, and a resume asks for it again."""

    kind = "interrupted"


class LLMBudgetExceeded(RunStopped, LLMError):
    """The run's budget of paid calls or tokens is used up; nothing was sent."""

    kind = "budget"


@dataclass(frozen=True)
class Failure:
    """A failed call as the client sees it: the error, whether to retry, and how long to wait
    when the server said so."""

    error: LLMError
    retryable: bool
    retry_after: float | None = None


def with_suffix(err: LLMError, suffix: str) -> LLMError:
    """A copy of `err` (same class and fields) with `suffix` appended to its message."""
    msg = str(err) + suffix
    if isinstance(err, LLMHTTPError):
        return type(err)(msg, status=err.status)
    if isinstance(err, LLMResponseError):
        return type(err)(msg, finish_reason=err.finish_reason)
    return type(err)(msg)


def snippet(text: str, n: int = 120) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= n else flat[:n] + "…"


def server_detail(body: object) -> str:
    """The server's own error message out of an error body."""
    if isinstance(body, dict):
        inner = body.get("error", body)
        if isinstance(inner, dict):
            for k in ("message", "detail", "msg"):
                if isinstance(inner.get(k), str):
                    return snippet(inner[k], 200)
        elif isinstance(inner, str):
            return snippet(inner, 200)
        return snippet(json.dumps(body), 200)
    if isinstance(body, str) and body.strip():
        return snippet(body, 200)
    return "no details"


def _retry_after(headers: Mapping[str, str]) -> float | None:
    """Seconds from `retry-after-ms` or `retry-after` (seconds or an HTTP date); None when
    absent or unusable (not a number or date, negative, NaN or infinite). The caller caps it."""
    ms = _seconds(headers.get("retry-after-ms"))
    if ms is not None:
        return ms / 1000.0
    value = headers.get("retry-after")
    if not value:
        return None
    seconds = _seconds(value)
    if seconds is not None:
        return seconds
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError, IndexError, OverflowError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return max(0.0, (when - datetime.now(UTC)).total_seconds())


def _seconds(value: str | None) -> float | None:
    """`value` as a finite number >= 0, else None."""
    try:
        seconds = float(value) if value else None
    except ValueError:
        return None
    return seconds if seconds is not None and math.isfinite(seconds) and seconds >= 0 else None


def describe_connection_error(exc: BaseException, url: str) -> str:
    """A plain sentence for why `url` could not be reached, from the exception chain."""
    parts = urlsplit(url)
    host = parts.hostname or url
    port = parts.port or (443 if parts.scheme == "https" else 80)
    seen: list[BaseException] = []
    cur: BaseException | None = exc
    while cur is not None and cur not in seen:
        seen.append(cur)
        cur = cur.__cause__ or cur.__context__
    for e in seen:
        if isinstance(e, socket.gaierror):
            return f"cannot resolve host {host!r} (DNS lookup failed); check base_url"
        if isinstance(e, ConnectionRefusedError):
            return (
                f"connection refused by {host}:{port}; is the server running and listening "
                f"on that port?"
            )
        if isinstance(e, ssl.SSLError):
            return f"TLS handshake with {host}:{port} failed ({e}); http vs https?"
    names = {type(e).__name__ for e in seen}
    if names & {"RemoteProtocolError", "ConnectionResetError", "ReadError", "BrokenPipeError"}:
        return f"{host}:{port} closed the connection without a complete answer"
    inner = seen[-1]
    return f"cannot connect to {redact_url(url)}: {inner}"


def openai_sdk() -> Any:
    """The `openai` package, imported on first use (it costs a third of a second)."""
    import openai  # loaded by the first LLM call only: commands without an LLM never import it

    return openai


def classify(e: openai.APIError, s: LLMSettings, model: str | None) -> Failure:
    """Map an `openai` exception to an `LLMError` and whether to retry it."""
    openai = openai_sdk()
    url = redact_url(s.effective_base_url)
    if isinstance(e, openai.APITimeoutError):
        err: LLMError = LLMTimeoutError(
            f"no answer from {url} within timeout_s={s.timeout_s:g} s; the server may be busy "
            f"or still loading the model (raise timeout_s: --timeout / {ENV_PREFIX}TIMEOUT_S)"
        )
        err.__cause__ = e
        return Failure(err, retryable=True)
    if isinstance(e, openai.APIConnectionError):
        err = LLMConnectionError(describe_connection_error(e, s.effective_base_url))
        err.__cause__ = e
        return Failure(err, retryable=True)
    if not isinstance(e, openai.APIStatusError):
        err = LLMResponseError(f"unusable reply from {url}: {e}")
        err.__cause__ = e
        return Failure(err, retryable=True)
    status = e.status_code
    detail = server_detail(e.body if e.body is not None else e.message)
    retry_after = None
    if status in (401, 403):
        what = "authentication failed" if status == 401 else "permission denied"
        keyed = "the key was rejected" if s.api_key else "no API key was set"
        err = LLMAuthError(
            f"{what} (HTTP {status}) at {url}: {keyed}; set {ENV_PREFIX}API_KEY or --api-key. "
            f"Server said: {detail}",
            status=status,
        )
    elif status == 404:
        err = LLMModelNotFound(
            f"not found (HTTP {status}) at {url}: model {model!r} is unknown to the server or "
            f"base_url is not the API root (often ending in /v1); `modevolve llm ping` lists "
            f"the served models. Server said: {detail}",
            status=status,
        )
    elif status == 429:
        err = LLMRateLimited(f"rate limited (HTTP 429) by {url}: {detail}", status=status)
        retry_after = _retry_after(e.response.headers)
    elif status >= 500 or status in _RETRY_STATUS:
        err = LLMServerError(f"server error (HTTP {status}) at {url}: {detail}", status=status)
        retry_after = _retry_after(e.response.headers) if status == 503 else None
    else:
        err = LLMBadRequest(
            f"bad request (HTTP {status}) at {url}: {detail}",
            status=status,
        )
    err.__cause__ = e
    return Failure(err, retryable=status in _RETRY_STATUS or status >= 500, retry_after=retry_after)
