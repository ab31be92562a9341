"""The simulator: state, planner interface, the paper's transition, metrics and invariants."""

from modevolve.sim.engine import (
    SimSettings,
    StepWatcher,
    decision_times,
    n_decisions,
    simulate,
    watching,
)
from modevolve.sim.invariants import check_invariants
from modevolve.sim.metrics import (
    TIMING_KEYS,
    Event,
    Move,
    PassengerRecord,
    SimResult,
    peak_rss_mb,
)
from modevolve.sim.state import (
    SEMANTICS,
    Plan,
    Planner,
    PlanningState,
    Semantics,
    VehicleView,
    check_semantics,
    is_semantics,
    plans_every_step,
)

__all__ = [
    "SEMANTICS",
    "TIMING_KEYS",
    "Event",
    "Move",
    "PassengerRecord",
    "Plan",
    "Planner",
    "PlanningState",
    "Semantics",
    "SimResult",
    "SimSettings",
    "StepWatcher",
    "VehicleView",
    "check_invariants",
    "check_semantics",
    "decision_times",
    "is_semantics",
    "n_decisions",
    "peak_rss_mb",
    "plans_every_step",
    "simulate",
    "watching",
]
