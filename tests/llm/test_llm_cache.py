"""The reply cache: replay without HTTP, replay_only misses, atomic and corrupt entries."""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable
from pathlib import Path

import pytest
from fake_server import FakeLLMServer, answer

from modevolve.llm import (
    CacheEntry,
    LLMCache,
    LLMCacheError,
    LLMCacheMiss,
    LLMClient,
    LLMConfigError,
    LLMSettings,
    request_key,
)
from modevolve.llm import cache as cache_mod

MSG = [{"role": "user", "content": "Propose an objective."}]
Make = Callable[..., LLMSettings]
MakeClient = Callable[..., LLMClient]


def _run(make_client: MakeClient, settings: LLMSettings, n: int = 3) -> list[str]:
    with make_client(settings) as client:
        return [client.complete(MSG, sample=i).text for i in range(n)]


def test_rerun_makes_zero_requests(
    fake_llm: FakeLLMServer, make_settings: Make, make_client: MakeClient, tmp_path: Path
) -> None:
    fake_llm.script(answer("<think>t0</think>a0"), answer("a1"), answer("a2"))
    first = _run(make_client, make_settings(cache_dir=tmp_path))
    assert fake_llm.chat_count == 3
    with make_client(cache_dir=tmp_path) as client:
        replies = [client.complete(MSG, sample=i) for i in range(3)]
    assert fake_llm.chat_count == 3  # nothing new went over HTTP
    assert [r.text for r in replies] == first == ["a0", "a1", "a2"]
    assert replies[0].reasoning == "t0"
    assert all(r.cached and r.attempts == 0 for r in replies)
    u = client.usage()
    assert (u.calls, u.cached_calls, u.attempts, u.total_tokens) == (0, 3, 0, 0)


def test_entry_holds_request_response_usage(
    fake_llm: FakeLLMServer, make_client: MakeClient, tmp_path: Path
) -> None:
    fake_llm.script(answer("x", prompt_tokens=3, completion_tokens=4))
    with make_client(cache_dir=tmp_path) as client:
        reply = client.complete(MSG, sample=7)
    path = LLMCache(tmp_path).path_for(reply.request_key)
    doc = json.loads(path.read_text())
    assert doc["schema"] == cache_mod.SCHEMA and doc["key"] == reply.request_key
    assert doc["request"] == {
        "schema": 1,
        "model": "fake-model",
        "messages": MSG,
        "temperature": 0.9,
        "max_tokens": 4096,
        "sample": 7,
    }
    assert request_key(doc["request"]) == reply.request_key
    assert doc["response"]["raw_text"] == "x"
    assert doc["usage"] == {"prompt_tokens": 3, "completion_tokens": 4}
    assert doc["created_at"] and doc["latency_s"] > 0


def test_key_ignores_endpoint_and_key_but_not_parameters(make_client: MakeClient) -> None:
    def key(**kw: object) -> str:
        temp = kw.pop("temperature", None)
        sample = kw.pop("sample", 0)
        client = make_client(**kw)
        return request_key(client.build_request(MSG, sample=sample, temperature=temp))  # type: ignore[arg-type]

    base = key()
    assert key(base_url="http://10.0.0.1:9/v1", api_key="sk-other-key-000000") == base
    assert key(temperature=0.9) == base  # the default made explicit
    assert key(sample=1) != base
    assert key(temperature=0.2) != base
    assert key(model="other") != base
    assert key(max_tokens=100) != base


def test_replay_only_miss_raises(
    fake_llm: FakeLLMServer, make_settings: Make, make_client: MakeClient, tmp_path: Path
):
    _run(make_client, make_settings(cache_dir=tmp_path), n=1)
    with make_client(cache_dir=tmp_path, replay_only=True) as client:
        assert client.complete(MSG, sample=0).cached
        with pytest.raises(LLMCacheMiss) as info:
            client.complete(MSG, sample=1)
    key = info.value.key
    assert key in str(info.value) and "missing" in str(info.value)
    assert "replay_only" in str(info.value) and info.value.kind == "cache_miss"
    assert fake_llm.chat_count == 1


def test_replay_only_works_without_a_server(
    make_settings: Make, make_client: MakeClient, tmp_path: Path
) -> None:
    with FakeLLMServer() as server:
        _run(make_client, make_settings(base_url=server.base_url, cache_dir=tmp_path), n=2)
    # the server is gone; replay still answers
    assert _run(
        make_client,
        make_settings(base_url=server.base_url, cache_dir=tmp_path, replay_only=True),
        2,
    )


def test_replay_only_needs_a_cache(make_client: MakeClient) -> None:
    with pytest.raises(LLMConfigError, match="replay_only needs a cache"):
        make_client(replay_only=True)


def test_leftover_tmp_file_is_a_miss(
    fake_llm: FakeLLMServer, make_client: MakeClient, tmp_path: Path
) -> None:
    client = make_client(cache_dir=tmp_path)
    key = request_key(client.build_request(MSG))
    path = LLMCache(tmp_path).path_for(key)
    path.parent.mkdir(parents=True)
    # a writer killed before its rename leaves only a partial tmp file
    (path.parent / f".{key}.12345{cache_mod.TMP_SUFFIX}").write_text('{"schema": "modev')
    assert client.cache is not None and client.cache.get(key) is None
    assert client.complete(MSG).text == "ok" and fake_llm.chat_count == 1
    assert client.complete(MSG).cached and fake_llm.chat_count == 1
    st = LLMCache(tmp_path).stats()
    assert (st.entries, st.tmp_files, st.corrupt) == (1, 1, 0)


def test_truncated_entry_is_a_miss_and_rewritten(
    fake_llm: FakeLLMServer,
    make_client: MakeClient,
    tmp_path: Path,
    caplog: pytest.LogCaptureFixture,
) -> None:
    reply = make_client(cache_dir=tmp_path).complete(MSG)
    path = LLMCache(tmp_path).path_for(reply.request_key)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    assert LLMCache(tmp_path).stats().corrupt == 1
    with caplog.at_level(logging.WARNING, logger="modevolve.llm.cache"):
        again = make_client(cache_dir=tmp_path).complete(MSG)
    assert not again.cached and fake_llm.chat_count == 2
    assert "corrupt" in caplog.text
    assert LLMCache(tmp_path).get(reply.request_key) is not None  # rewritten whole


def test_corrupt_entry_under_replay_only(make_client: MakeClient, tmp_path: Path) -> None:
    client = make_client(cache_dir=tmp_path, replay_only=True)
    key = request_key(client.build_request(MSG))
    path = LLMCache(tmp_path).path_for(key)
    path.parent.mkdir(parents=True)
    path.write_text("{}")
    with pytest.raises(LLMCacheMiss, match="is corrupt"):
        client.complete(MSG)


def test_entry_under_the_wrong_name_is_rejected(tmp_path: Path) -> None:
    cache = LLMCache(tmp_path)
    entry = CacheEntry("ab" * 32, {"m": 1}, "text", None, "m", "stop", 1, 2, 0.1)
    src = cache.put(entry)
    other = cache.path_for("cd" * 32)
    other.parent.mkdir(parents=True)
    other.write_bytes(src.read_bytes())
    assert cache.get("ab" * 32) == entry
    assert cache.get("cd" * 32) is None


def test_failed_rename_leaves_no_partial_entry(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = LLMCache(tmp_path)
    old = CacheEntry("ef" * 32, {"v": 1}, "old", None, "m", "stop", 1, 1, 0.1)
    cache.put(old)

    def crash(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cache_mod.os, "replace", crash)
    with pytest.raises(LLMCacheError, match="No space left"):
        cache.put(CacheEntry("ef" * 32, {"v": 1}, "new", None, "m", "stop", 1, 1, 0.1))
    monkeypatch.undo()
    assert cache.get("ef" * 32) == old
    assert not [p for p in os.listdir(cache.path_for("ef" * 32).parent) if p.endswith(".tmp")]


def test_unwritable_cache_does_not_fail_the_call(
    fake_llm: FakeLLMServer,
    make_client: MakeClient,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    def crash(src: str, dst: str) -> None:
        raise OSError(13, "Permission denied")

    monkeypatch.setattr(cache_mod.os, "replace", crash)
    with caplog.at_level(logging.WARNING, logger="modevolve.llm.client"):
        reply = make_client(cache_dir=tmp_path).complete(MSG)
    assert reply.text == "ok" and "not cached" in caplog.text


def test_cache_path_must_be_a_folder(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(LLMCacheError, match="not a folder"):
        LLMCache(f)
