"""Dispatchers: level 1 (assignment), level 2 (sequencing), manual objectives, baselines.

Importing the package loads none of them (`modevolve.lazy`): `dispatch.presets` stays cheap."""

from typing import TYPE_CHECKING

from modevolve.lazy import lazy_exports

__getattr__, __dir__ = lazy_exports(
    __name__,
    {"GreedyDispatcher": "greedy", "DISPATCHERS": "registry"},
)

if TYPE_CHECKING:
    from modevolve.dispatch.greedy import GreedyDispatcher
    from modevolve.dispatch.registry import DISPATCHERS

__all__ = ["DISPATCHERS", "GreedyDispatcher"]
