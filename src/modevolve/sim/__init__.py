"""The simulator: state, planner interface, the paper's transition, metrics and invariants."""

from modevolve.sim.engine import SEMANTICS, SimSettings, decision_times, simulate
from modevolve.sim.invariants import check_invariants
from modevolve.sim.metrics import Event, PassengerRecord, SimResult
from modevolve.sim.state import Plan, Planner, PlanningState, VehicleView

__all__ = [
    "SEMANTICS",
    "Event",
    "PassengerRecord",
    "Plan",
    "Planner",
    "PlanningState",
    "SimResult",
    "SimSettings",
    "VehicleView",
    "check_invariants",
    "decision_times",
    "simulate",
]
