"""Small cities, scenarios and answers shared by the LLM-search tests."""

from __future__ import annotations

import pytest
from llm_search_programs import three_zone_city

from modevolve.cities import City, load_city
from modevolve.scenarios import Request, Scenario, Vehicle, make_scenario


@pytest.fixture(scope="session")
def tiny() -> City:
    return three_zone_city()


@pytest.fixture(scope="session")
def small_nyc() -> Scenario:
    """16 passengers, 5 taxis, 900 s in NYC (three decision steps)."""
    return make_scenario(load_city("nyc"), 16, 5, 900, seed=3)


@pytest.fixture(scope="session")
def hand_scenario(tiny: City) -> Scenario:
    """Two taxis and three passengers in one step, on the three-zone city."""
    reqs = (Request(0, 1, 2, 10), Request(1, 2, 3, 20), Request(2, 3, 1, 30))
    vehs = (Vehicle(0, 1, 0), Vehicle(1, 3, 0))
    return Scenario(tiny, reqs, vehs, 300)
