"""The installed `modevolve evolve --proposer llm` against broken endpoints on 127.0.0.1 (issue 26).

The preflight's test chat request refuses every kind of broken reply at once (one line naming the
endpoint, exit 2); a break after the preflight stops the run within a bounded number of requests;
Ctrl-C during a retry's wait exits at once (130, with the resume line) and a second Ctrl-C does
not wait for requests in flight; and every setting is taken from its flag, else the environment,
else the config file, else its default, validated and reported as it was given.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from fake_server import FakeLLMServer, Step, answer, error, raw, slow

from modevolve.prompts import DEFAULT_OBJECTIVE_CODE

sys.path.insert(0, str(Path(__file__).parents[1]))
from test_cli_subprocess import SCRIPT, one_line_error  # the CLI tests' helpers

TINY = ["--scenario", "P10_C5_T600", "--population", "1", "--iterations", "0"]
GOOD = json.dumps({"obj_description": "the default", "obj_code": DEFAULT_OBJECTIVE_CODE})
FAST = {  # short retries, so that a test of the stop takes seconds
    "MODEVOLVE_LLM_MAX_RETRIES": "1",
    "MODEVOLVE_LLM_BACKOFF_INITIAL_S": "0.01",
    "MODEVOLVE_LLM_BACKOFF_MAX_S": "0.02",
}

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def _env(server: FakeLLMServer | None = None, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MODEVOLVE_LLM")}
    env.update({"NO_PROXY": "127.0.0.1,localhost", "COLUMNS": "200"})
    if server is not None:
        env.update(MODEVOLVE_LLM_BASE_URL=server.base_url, MODEVOLVE_LLM_MODEL="fake-model")
    env.update(extra)
    return env


def _run(*args: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(SCRIPT), "evolve", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


BROKEN: dict[str, tuple[Step, str]] = {
    "502": (error(502, "Bad Gateway"), "HTTP 502"),
    "503-retry-after": (error(503, headers={"Retry-After": "600"}), "HTTP 503"),
    "429-retry-after": (error(429, headers={"Retry-After": "600"}), "HTTP 429"),
    "400": (error(400, "max_tokens is too large"), "HTTP 400"),
    "no-choices": (raw(b'{"id": "x", "object": "chat.completion", "choices": []}'), "no choices"),
    "content-null": (answer(None), "empty answer"),
    "content-number": (raw(b'{"choices": [{"message": {"content": 5}}]}'), "not text"),
    "truncated": (raw(b'{"choices": [{"message": {"content": "po'), "not JSON"),
    "html": (raw(b"<html><p>Bad gateway</p></html>", "text/html"), "not JSON"),
    "json-list": (raw(b"[1, 2]"), "not an object"),
    "error-body": (raw(b'{"error": {"message": "the model is overloaded"}}'), "overloaded"),
}


@pytest.mark.parametrize("kind", list(BROKEN))
def test_preflight_refuses_a_broken_chat_endpoint_at_once(tmp_path: Path, kind: str) -> None:
    step, needle = BROKEN[kind]
    with FakeLLMServer(default=step) as server:  # /v1/models lists the model, chat is broken
        t0 = time.perf_counter()
        proc = _run("--proposer", "llm", *TINY, "--run-dir", "r", cwd=tmp_path, env=_env(server))
        elapsed = time.perf_counter() - t0
        one_line_error(proc, 2, f"the LLM endpoint {server.base_url} does not answer", needle)
        assert server.chat_count == 1 and server.models_count == 1  # one test request, no retry
    assert elapsed < 20
    assert not (tmp_path / "r").exists()  # before any work


@pytest.mark.parametrize("kind", ["502", "429-retry-after", "content-null", "truncated", "html"])
def test_a_break_after_the_preflight_stops_the_run_in_bounded_requests(
    tmp_path: Path, kind: str
) -> None:
    step, _ = BROKEN[kind]
    with FakeLLMServer(default=step) as server:
        server.script(answer("pong"))  # the preflight passes; then every chat request is broken
        args = ["--proposer", "llm", *TINY, "--population", "2", "--workers", "1", "--run-dir"]
        t0 = time.perf_counter()
        proc = _run(*args, "r", cwd=tmp_path, env=_env(server, **FAST))
        elapsed = time.perf_counter() - t0
        one_line_error(
            proc, 2, "failed 3 calls in a row", "continue with: modevolve evolve", "--resume"
        )
        # the preflight, one call with its retry, then 2 calls tried once (the one before failed)
        assert server.chat_count == 1 + 2 + 1 + 1
    assert elapsed < 30
    assert not (tmp_path / "r" / "summary.json").exists()
    assert not list((tmp_path / "r" / "individuals").glob("ind_*.json"))  # none answered: redone


def test_a_break_with_parallel_calls_stops_within_the_bound(tmp_path: Path) -> None:
    with FakeLLMServer(default=error(502)) as server:
        server.script(answer("pong"))
        args = ["--proposer", "llm", *TINY, "--population", "4", "--workers", "4"]
        proc = _run(*args, "--run-dir", "r", cwd=tmp_path, env=_env(server, **FAST))
        one_line_error(proc, 2, "failed 3 calls in a row", "--resume")
        # the preflight, the calls in flight with their retries, then calls tried once
        assert server.chat_count <= 1 + 4 * 2 + 3


def _popen(args: list[str], cwd: Path, env: dict[str, str]) -> tuple[subprocess.Popen[str], list]:
    """Start `modevolve evolve ARGS`; its stderr lines are collected as they come."""
    proc = subprocess.Popen(
        [str(SCRIPT), "evolve", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []
    assert proc.stderr is not None
    stream = proc.stderr
    threading.Thread(target=lambda: lines.extend(stream), daemon=True).start()
    return proc, lines


def _wait_for(what, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not what():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


@pytest.mark.parametrize(
    ("backoff_max", "workers", "shown"),
    [("600", "2", "600 s (Retry-After)"), ("600", "1", "600 s (Retry-After)"), (None, "2", "30 s")],
)
def test_ctrl_c_during_a_retry_after_wait_exits_at_once(
    tmp_path: Path, backoff_max: str | None, workers: str, shown: str
) -> None:
    with FakeLLMServer(default=error(429, "slow down", headers={"Retry-After": "600"})) as server:
        server.script(answer("pong"))
        extra = {"MODEVOLVE_LLM_BACKOFF_MAX_S": backoff_max} if backoff_max else {}
        args = ["--proposer", "llm", *TINY, "--population", "2", "--workers", workers, "--run-dir"]
        proc, lines = _popen([*args, "r"], tmp_path, _env(server, **extra))
        try:
            _wait_for(lambda: any(f"waiting {shown}" in line for line in lines))
            time.sleep(0.3)  # well inside the wait
            t0 = time.monotonic()
            proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=10)
            elapsed = time.monotonic() - t0
        finally:
            proc.kill()
    text = "".join(lines)
    assert rc == 130, text
    assert elapsed < 3.0, elapsed
    assert "stopped: interrupted after 0 of 2 individuals; continue with: modevolve" in text
    assert "--resume" in text and "Traceback" not in text
    if backoff_max is None:  # the default cap, said where the server asked for more
        assert "(Retry-After 600 s, capped at backoff_max_s=30)" in text


def test_second_ctrl_c_does_not_wait_for_requests_in_flight(tmp_path: Path) -> None:
    with FakeLLMServer(default=slow(60, GOOD), lifetime_s=90) as server:
        server.script(answer("pong"))
        args = ["--proposer", "llm", *TINY, "--population", "2", "--workers", "2", "--run-dir"]
        proc, lines = _popen([*args, "r"], tmp_path, _env(server))
        try:
            _wait_for(lambda: server.chat_count >= 2)  # an answer is being awaited
            time.sleep(0.3)
            proc.send_signal(signal.SIGINT)
            _wait_for(lambda: any("in flight" in line for line in lines), timeout=5)
            assert proc.poll() is None  # the first Ctrl-C waits for the answer in flight ...
            t0 = time.monotonic()
            proc.send_signal(signal.SIGINT)  # ... a second one does not
            rc = proc.wait(timeout=10)
            elapsed = time.monotonic() - t0
        finally:
            proc.kill()
    text = "".join(lines)
    assert rc == 130 and elapsed < 3.0, (rc, elapsed, text)
    assert "Ctrl-C again to quit at once" in text
    assert "interrupted twice" in text and "continue with: modevolve evolve" in text


# -- settings: flag > environment > config file > default, each validated as given ---------------


def _evolve_with_config(
    tmp_path: Path, toml: str, env: dict[str, str], flags: list[str]
) -> tuple[subprocess.CompletedProcess[str], FakeLLMServer]:
    """`evolve --proposer llm --config c.toml FLAGS` (c.toml holding `toml`) with `env` added,
    against a server that answers well; the finished process and the (stopped) server."""
    (tmp_path / "c.toml").write_text(toml)
    with FakeLLMServer(default=answer(GOOD)) as server:
        args = ["--proposer", "llm", *TINY, "--config", "c.toml", *flags, "--run-dir", "r"]
        return _run(*args, cwd=tmp_path, env=_env(server, **env)), server


def _sent_temperatures(server: FakeLLMServer) -> set[float]:
    """The temperatures of the run's chat requests (the preflight's test request sends 0)."""
    chats = [r.body for r in server.requests if r.path.endswith("/chat/completions")]
    return {float(b["temperature"]) for b in chats[1:] if b is not None}


@pytest.mark.parametrize(
    ("toml", "env", "flags", "sent"),
    [
        ("", {}, [], 0.9),
        ("[llm]\ntemperature = 0.2\n", {}, [], 0.2),
        ("[evolve]\ntemperature = 0.5\n", {}, [], 0.5),
        ("[llm]\ntemperature = 0.2\n", {"MODEVOLVE_LLM_TEMPERATURE": "0.3"}, [], 0.3),
        (
            "[llm]\ntemperature = 0.2\n",
            {"MODEVOLVE_LLM_TEMPERATURE": "0.3"},
            ["--temperature", "0.4"],
            0.4,
        ),
    ],
)
def test_temperature_sent_follows_flag_env_file_default(
    tmp_path: Path, toml: str, env: dict[str, str], flags: list[str], sent: float
) -> None:
    proc, server = _evolve_with_config(tmp_path, toml, env, flags)
    assert proc.returncode == 0, proc.stderr
    assert _sent_temperatures(server) == {sent}
    config = json.loads((tmp_path / "r" / "config.json").read_text())
    assert config["settings"]["temperature"] == sent  # the run records what it sent


@pytest.mark.parametrize(
    ("toml", "env", "flags", "needle"),
    [
        (
            "",
            {"MODEVOLVE_LLM_TEMPERATURE": "5"},
            [],
            "MODEVOLVE_LLM_TEMPERATURE=5: temperature: must",
        ),
        (
            "",
            {"MODEVOLVE_LLM_TEMPERATURE": "nan"},
            [],
            "temperature: must be a finite number in [0, 2",
        ),
        ("[llm]\ntemperature = 5\n", {}, [], "c.toml: [llm] temperature = 5: temperature: must be"),
        ("", {}, ["--temperature", "2.5"], "--temperature 2.5: temperature: must be"),
        ("", {"MODEVOLVE_LLM_TIMEOUT_S": "0"}, [], "MODEVOLVE_LLM_TIMEOUT_S=0: timeout_s: must"),
        ("[llm]\nconcurrency = 0\n", {}, [], "[llm] concurrency = 0: concurrency: must be a whole"),
        ("[llm]\nmax_retries = 1.5\n", {}, [], "max_retries"),
        (
            "",
            {"MODEVOLVE_LLM_BACKOFF_MAX_S": "1e9"},
            [],
            "backoff_max_s: must be a finite number in (0, 36",
        ),
        ('[llm]\ncache_dir = "c.toml/x"\n', {}, [], "cache_dir c.toml/x: "),
        (
            "[llm]\ntemperature = 0.2\n[evolve]\ntemperature = 0.5\n",
            {},
            [],
            "temperature is 0.5 in [evolve] but 0.2 in [llm]",
        ),
    ],
)
def test_invalid_settings_are_one_line_naming_their_source(
    tmp_path: Path, toml: str, env: dict[str, str], flags: list[str], needle: str
) -> None:
    proc, server = _evolve_with_config(tmp_path, toml, env, flags)
    one_line_error(proc, 2, needle)
    assert server.chat_count == 0  # refused before anything is sent


def test_config_cache_dir_wins_over_the_runs_cache(tmp_path: Path) -> None:
    (tmp_path / "c.toml").write_text('[llm]\ncache_dir = "shared-cache"\n')
    with FakeLLMServer(default=answer(GOOD)) as server:
        args = ["--proposer", "llm", *TINY, "--config", "c.toml", "--run-dir", "r"]
        proc = _run(*args, cwd=tmp_path, env=_env(server))
        assert proc.returncode == 0, proc.stderr
        sent = server.chat_count
        again = _run(*args[:-1], "r2", cwd=tmp_path, env=_env(server))  # a new run, same cache
        assert again.returncode == 0, again.stderr
        assert server.chat_count == sent + 1  # only the preflight: every answer was replayed
    assert list((tmp_path / "shared-cache").rglob("*.json"))
    assert not (tmp_path / "r" / "llm_cache").exists()


def test_file_settings_of_evolve_are_not_beaten_by_flag_defaults(tmp_path: Path) -> None:
    (tmp_path / "c.toml").write_text("[evolve]\nseed = 3\n")
    args = ["--proposer", "offline", *TINY, "--config", "c.toml"]
    assert _run(*args, "--run-dir", "a", cwd=tmp_path, env=_env()).returncode == 0
    assert _run(*args, "--seed", "4", "--run-dir", "b", cwd=tmp_path, env=_env()).returncode == 0
    seeds = [
        json.loads((tmp_path / d / "config.json").read_text())["settings"]["seed"] for d in "ab"
    ]
    assert seeds == [3, 4]


def test_no_replay_only_flag_beats_the_file(tmp_path: Path) -> None:
    (tmp_path / "c.toml").write_text("[llm]\nreplay_only = true\n")
    with FakeLLMServer(default=answer(GOOD)) as server:
        args = ["--proposer", "llm", *TINY, "--config", "c.toml", "--run-dir"]
        refused = _run(*args, "r", cwd=tmp_path, env=_env(server))
        one_line_error(refused, 2, "replay_only is on", "--no-replay-only")
        assert server.chat_count == 0
        proc = _run(*args, "r2", "--no-replay-only", cwd=tmp_path, env=_env(server))
        assert proc.returncode == 0, proc.stderr
        assert server.chat_count > 1
