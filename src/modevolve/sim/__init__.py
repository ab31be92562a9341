"""The simulator: state, planner interface, the paper's transition, metrics and invariants."""

from modevolve.sim.engine import (
    SEMANTICS,
    SimSettings,
    StepWatcher,
    decision_times,
    n_decisions,
    simulate,
    watching,
)
from modevolve.sim.invariants import check_invariants
from modevolve.sim.metrics import TIMING_KEYS, Event, PassengerRecord, SimResult, peak_rss_mb
from modevolve.sim.state import Plan, Planner, PlanningState, VehicleView

__all__ = [
    "SEMANTICS",
    "TIMING_KEYS",
    "Event",
    "PassengerRecord",
    "Plan",
    "Planner",
    "PlanningState",
    "SimResult",
    "SimSettings",
    "StepWatcher",
    "VehicleView",
    "check_invariants",
    "decision_times",
    "n_decisions",
    "peak_rss_mb",
    "simulate",
    "watching",
]
