"""On-disk cache of LLM replies, so a rerun replays instead of paying again.

Key: `request_key(request)` is the sha256 hex digest of the canonical JSON (sorted keys, no
whitespace, UTF-8, no NaN) of the request dict the client builds: the cache schema tag, `model`,
`messages` (exactly as sent), `temperature`, `max_tokens` and the caller's `sample` index. It
excludes the base URL (the same model replays whichever host or port served it) and the API key.

Layout: `<dir>/<key[:2]>/<key>.json`. Writes go to a temporary file in the same folder that is
fsynced and then renamed over the entry (`os.replace`), so a killed process leaves either the old
entry, the new one, or a stray `*.tmp` file (ignored, counted by `stats`), never a torn entry.
An unreadable entry (truncated, edited, wrong key) is logged and treated as a miss.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import tempfile
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from modevolve.errors import RunStopped
from modevolve.llm.settings import LLMError

logger = logging.getLogger(__name__)

SCHEMA = "modevolve.llm-cache/1"
TMP_SUFFIX = ".tmp"


class LLMCacheMiss(RunStopped, LLMError, LookupError):
    """`replay_only` is on and the cache holds no usable reply for a request."""

    kind = "cache_miss"

    def __init__(self, message: str, *, key: str) -> None:
        super().__init__(message)
        self.key = key


class LLMCacheError(LLMError, OSError):
    """The cache folder cannot be used (not a folder, not writable)."""

    kind = "cache"


def canonical_json(obj: object) -> bytes:
    """The canonical UTF-8 JSON of `obj`: sorted keys, compact separators, no NaN/Infinity."""
    return json.dumps(
        obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def request_key(request: Mapping[str, Any]) -> str:
    """The cache key of a request dict: sha256 hex of its canonical JSON."""
    return hashlib.sha256(canonical_json(request)).hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    """One stored reply with the request that produced it."""

    key: str
    request: Mapping[str, Any]
    raw_text: str
    reasoning_content: str | None
    model: str
    finish_reason: str | None
    prompt_tokens: int
    completion_tokens: int
    latency_s: float
    created_at: str = field(default_factory=lambda: datetime.now(UTC).isoformat())

    def to_json(self) -> dict[str, Any]:
        """The JSON document stored on disk."""
        return {
            "schema": SCHEMA,
            "key": self.key,
            "created_at": self.created_at,
            "request": dict(self.request),
            "response": {
                "raw_text": self.raw_text,
                "reasoning_content": self.reasoning_content,
                "model": self.model,
                "finish_reason": self.finish_reason,
            },
            "usage": {
                "prompt_tokens": self.prompt_tokens,
                "completion_tokens": self.completion_tokens,
            },
            "latency_s": self.latency_s,
        }

    @classmethod
    def from_json(cls, doc: object) -> CacheEntry:
        """Parse a stored document; raises `ValueError` saying what is wrong."""
        if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
            raise ValueError(f"not a {SCHEMA} document")
        try:
            resp, usage = doc["response"], doc["usage"]
            entry = cls(
                key=doc["key"],
                request=doc["request"],
                raw_text=resp["raw_text"],
                reasoning_content=resp.get("reasoning_content"),
                model=resp["model"],
                finish_reason=resp.get("finish_reason"),
                prompt_tokens=usage["prompt_tokens"],
                completion_tokens=usage["completion_tokens"],
                latency_s=doc["latency_s"],
                created_at=doc["created_at"],
            )
        except (KeyError, TypeError) as e:
            raise ValueError(f"missing or malformed field {e}") from None
        checks = (
            isinstance(entry.key, str),
            isinstance(entry.request, dict),
            isinstance(entry.raw_text, str),
            isinstance(entry.model, str),
            isinstance(entry.prompt_tokens, int),
            isinstance(entry.completion_tokens, int),
            isinstance(entry.latency_s, int | float),
            isinstance(entry.created_at, str),
            isinstance(entry.reasoning_content, str | None),
            isinstance(entry.finish_reason, str | None),
        )
        if not all(checks):
            raise ValueError("a field has the wrong type")
        return entry


@dataclass(frozen=True)
class CacheStats:
    """What a cache folder holds."""

    directory: Path
    entries: int
    corrupt: int
    tmp_files: int
    bytes: int
    prompt_tokens: int
    completion_tokens: int
    models: Mapping[str, int]
    oldest: str | None
    newest: str | None


class LLMCache:
    """A folder of JSON replies keyed by `request_key`; safe to share between threads/processes."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory).expanduser()
        if self.directory.exists() and not self.directory.is_dir():
            raise LLMCacheError(f"cache path {self.directory} exists and is not a folder")

    def __repr__(self) -> str:
        return f"LLMCache({str(self.directory)!r})"

    def path_for(self, key: str) -> Path:
        """Where the entry of `key` lives."""
        if len(key) < 3 or not all(c in "0123456789abcdef" for c in key):
            raise ValueError(f"not a cache key: {key!r}")
        return self.directory / key[:2] / f"{key}.json"

    def __contains__(self, key: str) -> bool:
        return self.get(key) is not None

    def get(self, key: str) -> CacheEntry | None:
        """The stored entry of `key`; `None` when missing or unreadable (logged as a warning)."""
        path = self.path_for(key)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return None
        except OSError as e:
            logger.warning("cannot read LLM cache entry %s (%s); treating it as a miss", path, e)
            return None
        try:
            entry = CacheEntry.from_json(json.loads(data.decode("utf-8")))
            if entry.key != key:
                raise ValueError(f"it holds key {entry.key[:16]}…")
        except ValueError as e:
            logger.warning(
                "LLM cache entry %s is corrupt (%s); treating it as a miss, it will be rewritten",
                path,
                e,
            )
            return None
        return entry

    def put(self, entry: CacheEntry) -> Path:
        """Store `entry` atomically (tmp file + fsync + rename); returns its path."""
        path = self.path_for(entry.key)
        payload = json.dumps(entry.to_json(), ensure_ascii=False, indent=1, allow_nan=False)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{entry.key}.", suffix=TMP_SUFFIX, dir=path.parent)
        except OSError as e:
            raise LLMCacheError(f"cannot write to LLM cache {self.directory}: {e}") from e
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(payload)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException as e:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            if isinstance(e, OSError):
                raise LLMCacheError(f"cannot write LLM cache entry {path}: {e}") from e
            raise
        _fsync_dir(path.parent)
        return path

    def stats(self) -> CacheStats:
        """Count entries, corrupt entries, stray tmp files, bytes, tokens and models."""
        entries = corrupt = tmp_files = size = prompt = completion = 0
        models: Counter[str] = Counter()
        stamps: list[str] = []
        if self.directory.is_dir():
            for path in sorted(self.directory.glob("??/*")):
                if not path.is_file():
                    continue
                size += path.stat().st_size
                if path.name.endswith(TMP_SUFFIX):
                    tmp_files += 1
                    continue
                if not path.name.endswith(".json"):
                    continue
                try:
                    entry = CacheEntry.from_json(json.loads(path.read_text(encoding="utf-8")))
                    if entry.key != path.stem:
                        raise ValueError("key does not match the file name")
                except (OSError, ValueError):
                    corrupt += 1
                    continue
                entries += 1
                prompt += entry.prompt_tokens
                completion += entry.completion_tokens
                models[entry.model] += 1
                stamps.append(entry.created_at)
        return CacheStats(
            directory=self.directory,
            entries=entries,
            corrupt=corrupt,
            tmp_files=tmp_files,
            bytes=size,
            prompt_tokens=prompt,
            completion_tokens=completion,
            models=dict(models),
            oldest=min(stamps) if stamps else None,
            newest=max(stamps) if stamps else None,
        )


def _fsync_dir(directory: Path) -> None:
    """Make a rename in `directory` durable where the OS allows it."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
