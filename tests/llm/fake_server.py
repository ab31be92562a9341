"""A scriptable OpenAI-compatible chat-completions server on 127.0.0.1, for tests.

`FakeLLMServer` serves `POST /v1/chat/completions` and `GET /v1/models` from a thread on an
ephemeral port. Each chat request consumes the next scripted `Step` (or the default step when the
script is empty) and is recorded, so tests can count requests and the most ever in flight.
It refuses requests past `max_requests` and shuts itself down after `lifetime_s`.

    with FakeLLMServer() as server:
        server.script(error(500), answer("hello"))
        ...  # point a client at server.base_url
        assert server.chat_count == 2
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from dataclasses import dataclass, field, replace
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

DEFAULT_MODEL = "fake-model"


@dataclass(frozen=True)
class Step:
    """What the server does with one chat request."""

    status: int = 200
    content: str | None = "ok"
    reasoning_content: str | None = None
    finish_reason: str = "stop"
    prompt_tokens: int = 10
    completion_tokens: int = 5
    error_message: str = "fake error"
    body: bytes | None = None  # raw body sent instead of the generated JSON
    content_type: str = "application/json"
    headers: tuple[tuple[str, str], ...] = ()
    delay_s: float = 0.0  # wait before answering (longer than the client timeout = a timeout)
    drop: bool = False  # close the connection without answering


def answer(content: str | None = "ok", **kw: Any) -> Step:
    """A normal completion with `content`."""
    return Step(content=content, **kw)


def error(
    status: int, message: str = "fake error", *, headers: dict[str, str] | None = None
) -> Step:
    """An HTTP error with an OpenAI-style `{"error": {...}}` body."""
    return Step(status=status, error_message=message, headers=tuple((headers or {}).items()))


def slow(delay_s: float, content: str = "ok") -> Step:
    """A completion sent after `delay_s` seconds."""
    return Step(content=content, delay_s=delay_s)


def raw(body: bytes, content_type: str = "application/json", status: int = 200) -> Step:
    """A response whose body is exactly `body`."""
    return Step(status=status, body=body, content_type=content_type)


def drop() -> Step:
    """Close the connection without any response."""
    return Step(drop=True)


@dataclass(frozen=True)
class Recorded:
    """One request the server received."""

    method: str
    path: str
    headers: dict[str, str]  # lower-case names
    body: dict[str, Any] | None


@dataclass
class _State:
    steps: deque[Step] = field(default_factory=deque)
    requests: list[Recorded] = field(default_factory=list)
    in_flight: int = 0
    max_in_flight: int = 0


class FakeLLMServer:
    """An OpenAI-compatible test server; see the module docstring."""

    def __init__(
        self,
        *,
        models: tuple[str, ...] = (DEFAULT_MODEL,),
        api_key: str | None = None,
        default: Step | None = None,
        max_requests: int = 500,
        lifetime_s: float = 60.0,
    ) -> None:
        self.models = models
        self.api_key = api_key
        self.default = default or answer("ok")
        self.max_requests = max_requests
        self.lifetime_s = lifetime_s
        self._lock = threading.Lock()
        self._state = _State()
        self._stopping = threading.Event()
        self._httpd: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None
        self._watchdog: threading.Timer | None = None
        self.port = 0

    # -- lifecycle ---------------------------------------------------------------------------

    def start(self) -> FakeLLMServer:
        """Bind 127.0.0.1 on a free port and serve from a daemon thread."""
        server = self

        class Handler(_Handler):
            owner = server

        httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        httpd.daemon_threads = True
        httpd.handle_error = lambda request, client_address: None  # type: ignore[method-assign]
        self._httpd = httpd
        self.port = httpd.server_address[1]
        self._thread = threading.Thread(
            target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )
        self._thread.start()
        self._watchdog = threading.Timer(self.lifetime_s, self.stop)
        self._watchdog.daemon = True
        self._watchdog.start()
        return self

    def stop(self) -> None:
        """Stop serving and free the port (idempotent); pending delays end at once."""
        self._stopping.set()
        with self._lock:
            httpd, self._httpd = self._httpd, None
        if httpd is not None:
            httpd.shutdown()
            httpd.server_close()
        if self._watchdog is not None and self._watchdog is not threading.current_thread():
            self._watchdog.cancel()

    def __enter__(self) -> FakeLLMServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def base_url(self) -> str:
        """The API root to give a client."""
        return f"http://127.0.0.1:{self.port}/v1"

    # -- scripting and inspection ------------------------------------------------------------

    def script(self, *steps: Step) -> None:
        """Queue steps for the next chat requests, in order."""
        with self._lock:
            self._state.steps.extend(steps)

    @property
    def pending(self) -> int:
        """Scripted steps not yet used."""
        with self._lock:
            return len(self._state.steps)

    @property
    def requests(self) -> list[Recorded]:
        """Every request received so far."""
        with self._lock:
            return list(self._state.requests)

    @property
    def chat_count(self) -> int:
        """Chat-completion requests received."""
        return sum(r.path.endswith("/chat/completions") for r in self.requests)

    @property
    def models_count(self) -> int:
        """Model-list requests received."""
        return sum(r.path.endswith("/models") for r in self.requests)

    @property
    def max_in_flight(self) -> int:
        """The most chat requests ever handled at the same time."""
        with self._lock:
            return self._state.max_in_flight

    # -- used by the handler -----------------------------------------------------------------

    def _record(self, rec: Recorded) -> bool:
        with self._lock:
            self._state.requests.append(rec)
            return len(self._state.requests) <= self.max_requests

    def _next_step(self) -> Step:
        with self._lock:
            return self._state.steps.popleft() if self._state.steps else self.default

    def _enter(self) -> None:
        with self._lock:
            self._state.in_flight += 1
            self._state.max_in_flight = max(self._state.max_in_flight, self._state.in_flight)

    def _leave(self) -> None:
        with self._lock:
            self._state.in_flight -= 1


def _error_body(message: str, status: int) -> bytes:
    return json.dumps({"error": {"message": message, "type": "fake", "code": status}}).encode()


class _Handler(BaseHTTPRequestHandler):
    owner: FakeLLMServer

    def log_message(self, format: str, *args: Any) -> None:
        return

    def _send(
        self,
        status: int,
        body: bytes,
        content_type: str = "application/json",
        headers: tuple[tuple[str, str], ...] = (),
    ) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        for name, value in headers:
            self.send_header(name, value)
        self.end_headers()
        self.wfile.write(body)

    def _begin(self) -> Recorded | None:
        length = int(self.headers.get("Content-Length") or 0)
        data = self.rfile.read(length) if length else b""
        try:
            body = json.loads(data) if data else None
        except ValueError:
            body = None
        headers = {k.lower(): v for k, v in self.headers.items()}
        rec = Recorded(self.command, self.path, headers, body)
        if not self.owner._record(rec):
            self._send(503, _error_body("fake server request limit reached", 503))
            return None
        key = self.owner.api_key
        if key is not None and self.headers.get("Authorization") != f"Bearer {key}":
            self._send(401, _error_body("Incorrect API key provided", 401))
            return None
        return rec

    def do_GET(self) -> None:
        rec = self._begin()
        if rec is None:
            return
        if rec.path.rstrip("/") != "/v1/models":
            self._send(404, b'{"detail":"Not Found"}')
            return
        data = [{"id": m, "object": "model", "owned_by": "fake"} for m in self.owner.models]
        self._send(200, json.dumps({"object": "list", "data": data}).encode())

    def do_POST(self) -> None:
        rec = self._begin()
        if rec is None:
            return
        if rec.path != "/v1/chat/completions":
            self._send(404, b'{"detail":"Not Found"}')
            return
        model = (rec.body or {}).get("model")
        if model not in self.owner.models:
            self._send(404, _error_body(f"The model `{model}` does not exist.", 404))
            return
        step = self.owner._next_step()
        # in flight while the request is being answered, up to (not including) the response's
        # bytes: a client sends its next request only once it has read this one's response, and
        # this thread may run `_leave` after that, which must not count as three in flight
        self.owner._enter()
        try:
            if step.delay_s:
                self.owner._stopping.wait(step.delay_s)
        finally:
            self.owner._leave()
        self._play(step, str(model))

    def _play(self, step: Step, model: str) -> None:
        if step.drop:
            self.close_connection = True
            return
        if step.body is not None:
            self._send(step.status, step.body, step.content_type, step.headers)
            return
        if step.status != 200:
            self._send(
                step.status, _error_body(step.error_message, step.status), headers=step.headers
            )
            return
        message: dict[str, Any] = {"role": "assistant", "content": step.content}
        if step.reasoning_content is not None:
            message["reasoning_content"] = step.reasoning_content
        body = {
            "id": f"chatcmpl-{time.monotonic_ns()}",
            "object": "chat.completion",
            "created": int(time.time()),
            "model": model,
            "choices": [{"index": 0, "message": message, "finish_reason": step.finish_reason}],
            "usage": {
                "prompt_tokens": step.prompt_tokens,
                "completion_tokens": step.completion_tokens,
                "total_tokens": step.prompt_tokens + step.completion_tokens,
            },
        }
        self._send(200, json.dumps(body).encode(), headers=step.headers)


def with_delay(step: Step, delay_s: float) -> Step:
    """`step` answered after `delay_s` seconds."""
    return replace(step, delay_s=delay_s)
