"""`modevolve llm ping` and `cache-stats` through typer's CliRunner."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from fake_server import FakeLLMServer, answer, raw
from typer.testing import CliRunner

from modevolve.cli.llm import llm_app
from modevolve.llm import LLMClient, LLMSettings

runner = CliRunner()
Make = Callable[..., LLMSettings]


def _ping(*args: str, env: dict[str, str] | None = None):
    return runner.invoke(llm_app, ["ping", "--timeout", "2", *args], env=env)


def test_ping_ok(fake_llm: FakeLLMServer) -> None:
    fake_llm.script(answer("pong"))
    result = _ping("--base-url", fake_llm.base_url, "--model", "fake-model")
    assert result.exit_code == 0, result.output
    assert "1 listed: fake-model" in result.stdout
    assert "answered 'pong'" in result.stdout and "OK" in result.stdout
    assert fake_llm.chat_count == 1 and fake_llm.models_count == 1
    assert fake_llm.requests[-1].body["temperature"] == 0.0  # type: ignore[index]


def test_ping_uses_env_and_the_only_model(fake_llm: FakeLLMServer) -> None:
    result = _ping(env={"MODEVOLVE_LLM_BASE_URL": fake_llm.base_url})
    assert result.exit_code == 0, result.output
    assert "fake-model answered" in result.stdout


def test_ping_config_file(fake_llm: FakeLLMServer, tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[llm]\nbase_url = "{fake_llm.base_url}"\nmodel = "fake-model"\n')
    result = _ping("--config", str(cfg))
    assert result.exit_code == 0, result.output


def test_ping_401() -> None:
    with FakeLLMServer(api_key="sk-right-key-123456") as server:
        result = _ping("--base-url", server.base_url, "--api-key", "sk-wrong-key-987654")
    assert result.exit_code == 1
    assert "authentication failed (HTTP 401)" in result.stderr
    assert "sk-wrong-key-987654" not in result.output  # the key is redacted
    assert "sk-…7654" in result.stdout


def test_ping_connection_refused() -> None:
    with FakeLLMServer() as server:
        url = server.base_url
    result = _ping("--base-url", url, "--model", "m")
    assert result.exit_code == 1
    assert "connection refused" in result.stderr and "is the server running" in result.stderr


def test_ping_model_not_found(fake_llm: FakeLLMServer) -> None:
    result = _ping("--base-url", fake_llm.base_url, "--model", "gpt-99")
    assert result.exit_code == 1
    assert "'gpt-99' is not among the listed models" in result.stdout
    assert "HTTP 404" in result.stderr and "Served models: fake-model" in result.stderr


def test_ping_non_json(fake_llm: FakeLLMServer) -> None:
    fake_llm.script(raw(b"<!doctype html><p>Welcome</p>", "text/html"))
    result = _ping("--base-url", fake_llm.base_url, "--model", "fake-model")
    assert result.exit_code == 1
    assert "not JSON" in result.stderr and "/v1" in result.stderr


def test_ping_empty_answer_of_a_reasoning_model(fake_llm: FakeLLMServer) -> None:
    fake_llm.script(answer("<think>so many thoughts", finish_reason="length"))
    result = _ping("--base-url", fake_llm.base_url, "--model", "fake-model")
    assert result.exit_code == 0, result.output
    assert "answer was empty within 256 tokens" in result.stdout


def test_ping_not_configured() -> None:
    result = _ping()
    assert result.exit_code == 1
    assert "No LLM endpoint is configured" in result.stderr
    assert "MODEVOLVE_LLM_BASE_URL" in result.stderr


def test_ping_bad_setting() -> None:
    result = _ping("--base-url", "localhost:8000")
    assert result.exit_code == 1 and "must be an http(s) URL" in result.stderr


def test_cache_stats(fake_llm: FakeLLMServer, make_settings: Make, tmp_path: Path) -> None:
    with LLMClient(make_settings(cache_dir=tmp_path)) as client:
        client.complete([{"role": "user", "content": "x"}], sample=0)
        client.complete([{"role": "user", "content": "x"}], sample=1)
    result = runner.invoke(llm_app, ["cache-stats", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "entries      2" in result.stdout and "fake-model: 2" in result.stdout
    assert "20 prompt + 10 completion" in result.stdout
    missing = runner.invoke(llm_app, ["cache-stats", str(tmp_path / "nope")])
    assert missing.exit_code == 1 and "not a folder" in missing.stderr
