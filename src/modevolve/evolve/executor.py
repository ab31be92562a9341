"""Executors run the evaluations of a generation in parallel; results come back as they finish.

`LocalExecutor` uses processes (CPU-bound offline runs) or threads (LLM runs, so that waiting for
the model overlaps with solving). A distributed engine implements the same `Executor` protocol.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import (
    Executor as _FuturesExecutor,
)
from concurrent.futures import (
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    as_completed,
)
from typing import Any, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Map a function over items; yield (index, result) pairs in completion order, on
    `workers` parallel workers."""

    workers: int

    def map_unordered(
        self, fn: Callable[..., R], items: Sequence[Any]
    ) -> Iterator[tuple[int, R]]: ...

    def close(self) -> None: ...


def _ignore_sigint() -> None:
    """Worker processes leave Ctrl-C to the parent, which stops the run and says so."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)


class LocalExecutor:
    """`kind` "process", "thread" or "serial" (in-process, for debugging and tiny runs)."""

    def __init__(self, kind: str = "process", workers: int = 0) -> None:
        if kind not in ("process", "thread", "serial"):
            raise ValueError(f"executor kind must be process, thread or serial, got {kind!r}")
        self.kind = kind
        self.workers = workers or default_workers()
        self._pool: _FuturesExecutor | None = None

    def _get(self) -> _FuturesExecutor:
        if self._pool is None:
            if self.kind == "process":
                self._pool = ProcessPoolExecutor(
                    max_workers=self.workers, initializer=_ignore_sigint
                )
            else:
                self._pool = ThreadPoolExecutor(max_workers=self.workers)
        return self._pool

    def map_unordered(self, fn: Callable[..., R], items: Sequence[Any]) -> Iterator[tuple[int, R]]:
        if self.kind == "serial" or self.workers == 1 or len(items) <= 1:
            for i, item in enumerate(items):
                yield i, fn(*item)
            return
        pool = self._get()
        futures = {pool.submit(fn, *item): i for i, item in enumerate(items)}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
