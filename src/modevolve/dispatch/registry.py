"""Method names of `modevolve simulate --method` and the planners behind them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from modevolve.dispatch.assignment import AssignmentSettings
from modevolve.dispatch.code_objective import CodeObjective, StepwiseObjective
from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.objectives import MANUAL_OBJECTIVES, manual_objective
from modevolve.dispatch.presets import get_preset
from modevolve.dispatch.two_level import SequencingSettings, TwoLevelDispatcher
from modevolve.errors import ModevolveError
from modevolve.sim.state import Planner

DISPATCHERS: dict[str, str] = {
    "two-level": "the paper's two-level dispatcher with a level-1 objective (--objective)",
    "greedy": "nearest-available-taxi greedy, FIFO by request time",
}


def resolve_objective(spec: str) -> Any:
    """A manual objective by name, a file of objective code in the paper's format, or a folder of
    per-step files (`step_000.txt`, ...) such as an evolution's best individual."""
    if spec in MANUAL_OBJECTIVES:
        return manual_objective(spec)
    path = Path(spec)
    if path.is_dir():
        return StepwiseObjective(path)
    if path.is_file() or spec == "-":
        return CodeObjective.from_file(spec)
    raise ModevolveError(
        f"unknown objective {spec!r}: not one of {', '.join(MANUAL_OBJECTIVES)} and not a file"
    )


def make_dispatcher(
    method: str = "two-level",
    *,
    objective: str | Any = "default",
    tie_seed: int | None = None,
    backend: str = "highs",
    level1: str = "auto",
    time_limit: float | None = None,
    workers: int = 1,
    preset: str | None = None,
) -> Planner:
    """Build the planner for a method name. `preset` (`dispatch.presets`) sets the level-1
    mode; by default an evolution's best steps replay with the preset their run recorded."""
    if method == "greedy":
        return GreedyDispatcher()
    if method == "two-level":
        obj = resolve_objective(objective) if isinstance(objective, str) else objective
        chosen = get_preset(preset or getattr(obj, "preset", None) or "paper")
        return TwoLevelDispatcher(
            obj,
            assignment=AssignmentSettings(
                backend=backend, time_limit=time_limit, tie_seed=tie_seed, method=level1
            ),
            sequencing=SequencingSettings(workers=workers),
            level1_mode=chosen.level1_mode,
        )
    raise ModevolveError(f"unknown method {method!r}; choose one of {', '.join(DISPATCHERS)}")
