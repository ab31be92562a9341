"""Repositioning idle taxis (issue 24): a demand forecast that never reads the scenario's own
requests, the rebalancing LP and its look-ahead variant, and the planner that composes them with
any method's planner (`docs/repositioning.md`)."""

from modevolve.reposition.forecast import DemandForecast, forecast_for
from modevolve.reposition.planner import RepositioningPlanner, repositioning_planner
from modevolve.reposition.policy import POLICIES, Rebalancing, get_policy

__all__ = [
    "POLICIES",
    "DemandForecast",
    "Rebalancing",
    "RepositioningPlanner",
    "forecast_for",
    "get_policy",
    "repositioning_planner",
]
