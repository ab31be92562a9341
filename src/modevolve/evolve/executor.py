"""Executors run the evaluations of a generation in parallel; results come back as they finish.

`LocalExecutor` uses processes (CPU-bound offline runs) or threads (LLM runs, so that waiting for
the model overlaps with solving). A distributed engine implements the same `Executor` protocol.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import (
    Executor as _FuturesExecutor,
)
from concurrent.futures import (
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    as_completed,
    wait,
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


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during `map_unordered`: `finished` holds the (index, result) pairs of the items
    that were running and finished while the interrupt waited for them (not yielded)."""

    def __init__(self, finished: list[tuple[int, Any]]) -> None:
        super().__init__()
        self.finished = finished


def map_keeping(
    executor: Executor,
    fn: Callable[..., R],
    items: Sequence[Any],
    keep: Callable[[int, R], None],
) -> None:
    """`keep` every result of `executor.map_unordered(fn, items)` as it comes; on Ctrl-C also
    every result that finished before the stop (see `Interrupted`), then re-raise it."""
    results = executor.map_unordered(fn, items)
    kept: set[int] = set()
    current: tuple[int, R] | None = None
    try:
        for current in results:
            keep(*current)
            kept.add(current[0])
    except KeyboardInterrupt as stop:
        finished = stop.finished if isinstance(stop, Interrupted) else _stop(results)
        if current is not None:
            finished.insert(0, current)  # the interrupt may have cut its `keep` short
        for k, r in finished:
            if k not in kept:
                keep(k, r)
                kept.add(k)
        raise


def _stop(results: Iterator[tuple[int, Any]]) -> list[tuple[int, Any]]:
    """Interrupt a suspended `map_unordered` generator; the results it then collects."""
    if not isinstance(results, Generator):
        return []
    try:
        results.throw(KeyboardInterrupt())
    except Interrupted as stop:
        return stop.finished
    except (KeyboardInterrupt, StopIteration):
        pass
    return []


def _finished(futures: dict[Future[Any], int], pending: set[Future[Any]]) -> list[tuple[int, Any]]:
    """Cancel the pending futures that have not started and wait for the running ones (a
    second Ctrl-C gives up on them); the (index, result) pairs of those that succeeded."""
    running = [f for f in pending if not f.cancel()]
    wait(running)
    return [(futures[f], f.result()) for f in running if f.exception() is None]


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
        pending = set(futures)
        try:
            for fut in as_completed(futures):
                pending.discard(fut)
                yield futures[fut], fut.result()
        except KeyboardInterrupt:
            raise Interrupted(_finished(futures, pending)) from None
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
