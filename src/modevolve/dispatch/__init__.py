"""Dispatchers: level 1 (assignment), level 2 (sequencing), manual objectives, baselines."""

from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.registry import DISPATCHERS, make_dispatcher

__all__ = ["DISPATCHERS", "GreedyDispatcher", "make_dispatcher"]
