"""`RayExecutor`: the `Executor` protocol on Ray (optional: `pip install 'modevolve[ray]'`).

`RayExecutor()` starts a local Ray instance (``num_cpus=workers``); `RayExecutor(address=...)`
joins a running cluster (``ray start --head`` on one machine, ``ray start --address=...`` on the
others). On a cluster every node needs modevolve installed, and the bench directory must be on a
filesystem all nodes share (evolution run dirs are written by the workers). Results come back in
completion order, as with `LocalExecutor`; runs are deterministic, so both give the same results.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from modevolve.optional import import_optional

log = logging.getLogger(__name__)
R = TypeVar("R")


def _call(fn: Callable[..., Any], *args: Any) -> Any:
    return fn(*args)


class RayExecutor:
    """Map a function over items as Ray tasks (one CPU each); yield (index, result) pairs."""

    def __init__(
        self,
        address: str | None = None,
        workers: int = 0,
        init_kwargs: dict[str, Any] | None = None,
    ) -> None:
        ray = import_optional("ray", "the Ray executor needs ray", "pip install 'modevolve[ray]'")
        self._ray = ray
        self._owns = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "log_to_driver": False,
                "logging_level": logging.WARNING,
            }
            if address is not None:
                kwargs["address"] = address
            elif workers:
                kwargs["num_cpus"] = workers
            kwargs.update(init_kwargs or {})
            ray.init(**kwargs)
            self._owns = True
        self._remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        self.workers = int(ray.cluster_resources().get("CPU", 0))
        log.info("Ray executor with %d CPUs (%s)", self.workers, address or "local instance")

    def map_unordered(self, fn: Callable[..., R], items: Sequence[Any]) -> Iterator[tuple[int, R]]:
        ray = self._ray
        refs = {self._remote.remote(fn, *item): i for i, item in enumerate(items)}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    yield refs[ref], ray.get(ref)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns = False
