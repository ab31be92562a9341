"""Fixtures for the LLM tests: a fake endpoint and fast settings pointing at it."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import Any

import openai
import pytest
from fake_server import FakeLLMServer

from modevolve.llm import LLMClient, LLMSettings

_PROXY_VARS = ("HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy", "https_proxy", "all_proxy")


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """No MODEVOLVE_LLM_* or proxy variables from the developer's shell leak into a test."""
    for name in list(os.environ):
        if name.startswith("MODEVOLVE_LLM_") or name in _PROXY_VARS:
            monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1,localhost")


@pytest.fixture
def fake_llm() -> Iterator[FakeLLMServer]:
    """A running fake OpenAI-compatible server on 127.0.0.1, stopped after the test."""
    with FakeLLMServer(lifetime_s=30.0) as server:
        yield server


@pytest.fixture
def make_settings(fake_llm: FakeLLMServer) -> Callable[..., LLMSettings]:
    """Build settings for the fake server with short timeouts and backoffs; kwargs override."""

    def make(**overrides: Any) -> LLMSettings:
        values: dict[str, Any] = {
            "base_url": fake_llm.base_url,
            "model": "fake-model",
            "timeout_s": 2.0,
            "max_retries": 2,
            "backoff_initial_s": 0.01,
            "backoff_max_s": 0.05,
        }
        values.update(overrides)
        return LLMSettings(**values)

    return make


@pytest.fixture(scope="session")
def shared_http_client() -> Iterator[Any]:
    """One HTTP client for the whole session, so each test skips loading the CA store."""
    client = openai.DefaultHttpxClient()
    yield client
    client.close()


@pytest.fixture
def make_client(make_settings: Callable[..., LLMSettings], shared_http_client: Any):
    """Build an `LLMClient` on the shared HTTP client; `settings` or setting overrides."""

    def make(
        settings: LLMSettings | None = None,
        *,
        sleep: Callable[[float], None] | None = None,
        **overrides: Any,
    ) -> LLMClient:
        extra: dict[str, Any] = {"sleep": sleep} if sleep is not None else {}
        return LLMClient(
            settings or make_settings(**overrides), http_client=shared_http_client, **extra
        )

    return make
