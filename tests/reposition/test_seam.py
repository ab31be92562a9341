"""The registry's seam: `none` is the method's own planner; another policy wraps any planner and
needs the scenario; the forecast window starts after what the planner already sees."""

from __future__ import annotations

import pytest

from modevolve.errors import ModevolveError
from modevolve.registry import PlannerRequest, make_planner, run_method, with_reposition
from modevolve.reposition import RepositioningPlanner, forecast_for, get_policy
from modevolve.scenarios import Request, Scenario, Vehicle, make_scenario
from modevolve.sim import PlanningState, VehicleView


def test_none_is_the_planner_itself(nyc) -> None:
    sc = make_scenario(nyc, 10, 5, 600, seed=0)
    planner = make_planner("greedy", scenario=sc)
    assert with_reposition(planner, PlannerRequest(sc)) is planner
    wrapped = make_planner("greedy", scenario=sc, reposition="lookahead")
    assert (
        isinstance(wrapped, RepositioningPlanner) and wrapped.name == "greedy+reposition-lookahead"
    )
    with pytest.raises(ModevolveError, match="unknown repositioning 'far'"):
        make_planner("greedy", scenario=sc, reposition="far")
    with pytest.raises(ModevolveError, match="needs the scenario"):
        make_planner("greedy", reposition="lp")
    with pytest.raises(ModevolveError, match="plans once"):
        run_method(sc, "clairvoyant", reposition="lp")


def test_none_runs_as_before(nyc) -> None:
    sc = make_scenario(nyc, 30, 10, 600, seed=2)
    a = run_method(sc, "greedy", semantics="online")
    b = run_method(sc, "greedy", semantics="online", reposition="none")
    assert a.records == b.records and a.moves == b.moves == ()


def state(tiny, lookahead: int) -> PlanningState:
    """Two idle taxis at zone 1 at t=0; nothing to plan."""
    views = (VehicleView(0, 1, 0, False), VehicleView(1, 1, 0, False))
    return PlanningState(
        0, 0, 1, tiny, views, (), frozenset(), frozenset(), "paper", 300, lookahead
    )


def test_the_window_starts_after_the_visible_batch(tiny) -> None:
    """Every request of a 300 s scenario is visible at t=0 under paper semantics (lookahead
    300): there is nothing left to forecast and nothing moves; online (lookahead 1), the three
    zones expect 6.6 requests each (equal origin shares), the two taxis are targeted to zones 1
    and 2 (ties: the lowest index first), so one of them moves to zone 2."""
    reqs = tuple(Request(i, 2 + i % 2, 1, 10 * i) for i in range(20))
    sc = Scenario(tiny, reqs, (Vehicle(0, 1, 0), Vehicle(1, 1, 0)), 300)
    policy, forecast = get_policy("lp"), forecast_for(sc)
    assert policy.moves(state(tiny, 300), forecast, ()) == {}
    assert sorted(policy.moves(state(tiny, 1), forecast, ()).values()) == [2]
