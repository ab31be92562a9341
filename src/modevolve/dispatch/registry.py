"""Method names of `modevolve simulate --method` and the planners behind them."""

from __future__ import annotations

from typing import Any

from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.errors import ModevolveError
from modevolve.sim.state import Planner

METHODS: dict[str, str] = {
    "greedy": "nearest-available-taxi greedy, FIFO by request time",
}


def make_planner(method: str, **options: Any) -> Planner:
    """Build the planner for a method name (options are method specific)."""
    if method == "greedy":
        return GreedyDispatcher()
    raise ModevolveError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
