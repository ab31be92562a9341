"""The simulator: state, planner interface, the paper's transition, metrics and invariants."""

from modevolve.sim.engine import (
    SimSettings,
    StepWatcher,
    decision_times,
    n_decisions,
    simulate,
    watching,
)
from modevolve.sim.invariants import check_compact, check_invariants
from modevolve.sim.metrics import (
    TIMING_KEYS,
    Event,
    Move,
    PassengerRecord,
    SimResult,
    peak_rss_mb,
)
from modevolve.sim.records import (
    COMPACT_MIN_REQUESTS,
    RecordArrays,
    compact_mode,
    compact_records,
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
    "COMPACT_MIN_REQUESTS",
    "SEMANTICS",
    "TIMING_KEYS",
    "Event",
    "Move",
    "PassengerRecord",
    "Plan",
    "Planner",
    "PlanningState",
    "RecordArrays",
    "Semantics",
    "SimResult",
    "SimSettings",
    "StepWatcher",
    "VehicleView",
    "check_compact",
    "check_invariants",
    "check_semantics",
    "compact_mode",
    "compact_records",
    "decision_times",
    "is_semantics",
    "n_decisions",
    "peak_rss_mb",
    "plans_every_step",
    "simulate",
    "watching",
]
