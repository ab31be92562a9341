"""Dispatchers: level 1 (assignment), level 2 (sequencing), manual objectives, baselines."""

from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.registry import DISPATCHERS

__all__ = ["DISPATCHERS", "GreedyDispatcher"]
