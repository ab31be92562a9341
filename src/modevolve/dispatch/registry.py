"""The dispatch-level methods' factories (registered in `modevolve.registry`) and `--objective`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from modevolve.dispatch.assignment import AssignmentSettings
from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.objectives import MANUAL_OBJECTIVES, manual_objective
from modevolve.dispatch.presets import Preset, get_preset
from modevolve.dispatch.two_level import ObjectiveSource, SequencingSettings, TwoLevelDispatcher
from modevolve.errors import ModevolveError
from modevolve.registry import REGISTRY, PlannerRequest
from modevolve.sim.state import Planner
from modevolve.solvers import require_backend

#: The dispatch-level methods, name -> description (registered in `modevolve.registry`).
DISPATCHERS: Mapping[str, str] = REGISTRY.provided_by(__name__)


def resolve_objective(spec: str) -> ObjectiveSource:
    """A manual objective by name, a file of objective code in the paper's format, or a folder of
    per-step files (`step_000.txt`, ...) such as an evolution's best individual."""
    if spec in MANUAL_OBJECTIVES:
        return manual_objective(spec)
    from modevolve.dispatch.code_objective import CodeObjective, StepwiseObjective  # (0.1 s)

    path = Path(spec)
    if path.is_dir():
        return StepwiseObjective(path)
    if path.is_file() or spec == "-":
        return CodeObjective.from_file(spec)
    raise ModevolveError(
        f"unknown objective {spec!r}: not one of {', '.join(MANUAL_OBJECTIVES)} and not a file"
    )


def two_level(
    *,
    objective: str | ObjectiveSource = "default",
    tie_seed: int | None = None,
    backend: str = "highs",
    level1: str = "auto",
    time_limit: float | None = None,
    workers: int = 1,
    preset: Preset | str | None = None,
    fallbacks: str = "default",
) -> TwoLevelDispatcher:
    """The two-level dispatcher. `preset` (`dispatch.presets`; a name is resolved here) sets
    the level-1 mode; by default an evolution's best steps replay with the preset their run
    recorded. `fallbacks`: what a failing objective does (`two_level.FALLBACK_POLICIES`)."""
    require_backend(backend)
    obj = resolve_objective(objective) if isinstance(objective, str) else objective
    if isinstance(preset, str):
        preset = get_preset(preset) if preset else None
    recorded: Preset | None = getattr(obj, "preset", None)  # a steps folder's (`replay.json`)
    chosen = preset or recorded or get_preset("paper")
    return TwoLevelDispatcher(
        obj,
        assignment=AssignmentSettings(
            backend=backend, time_limit=time_limit, tie_seed=tie_seed, method=level1
        ),
        sequencing=SequencingSettings(workers=workers),
        level1_mode=chosen.level1_mode,
        fallbacks=fallbacks,
    )


def two_level_planner(request: PlannerRequest) -> Planner:
    """Factory of the `two-level` method: `request.options` are `two_level`'s keywords."""
    return two_level(**request.options)


def greedy_planner(request: PlannerRequest) -> Planner:
    """Factory of the `greedy` method (its options may only name the highs/gurobi backend)."""
    require_backend(str(request.options.get("backend", "highs")))
    return GreedyDispatcher()
