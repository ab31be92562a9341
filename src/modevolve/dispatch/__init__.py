"""Dispatchers: level 1 (assignment), level 2 (sequencing), manual objectives, baselines."""

from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.registry import METHODS, make_planner

__all__ = ["METHODS", "GreedyDispatcher", "make_planner"]
