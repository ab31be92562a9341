"""modevolve: LLM-designed assignment objectives, solver-enforced constraints, harmony search.

The small public surface; everything the CLI does is one of these calls.
"""

from modevolve.cities import City, load_city
from modevolve.dispatch import GreedyDispatcher, make_planner
from modevolve.errors import DataError, ModevolveError, PlanError
from modevolve.scenarios import (
    SUITE,
    Request,
    Scenario,
    Vehicle,
    load_instance,
    make_scenario,
    resolve_scenario,
    save_instance,
    suite_scenario,
)
from modevolve.sim import Plan, Planner, PlanningState, SimResult, check_invariants, simulate

load_scenario = resolve_scenario

__version__ = "0.1.0"

__all__ = [
    "SUITE",
    "City",
    "DataError",
    "GreedyDispatcher",
    "ModevolveError",
    "Plan",
    "PlanError",
    "Planner",
    "PlanningState",
    "Request",
    "Scenario",
    "SimResult",
    "Vehicle",
    "check_invariants",
    "load_city",
    "load_instance",
    "load_scenario",
    "make_planner",
    "make_scenario",
    "resolve_scenario",
    "save_instance",
    "simulate",
    "suite_scenario",
]
