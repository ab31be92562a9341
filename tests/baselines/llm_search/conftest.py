"""Small cities, scenarios and answers shared by the LLM-search tests."""

from __future__ import annotations

import numpy as np
import pytest

from modevolve.cities import City, load_city
from modevolve.scenarios import Request, Scenario, Vehicle, make_scenario


def three_zone_city() -> City:
    """Zones 1, 2, 3 with asymmetric travel times."""
    tt = np.array([[0, 100, 200], [100, 0, 160], [200, 150, 0]], dtype=float)
    return City("tiny", (1, 2, 3), ("A", "B", "C"), tt, np.ones((3, 3)) - np.eye(3), source="test")


def fenced(code: str, thought: str | None = None) -> str:
    """An answer in the EoH format: the idea in braces, then a fenced block."""
    head = f"{{{thought}}}\n\n" if thought is not None else ""
    return f"{head}```python\n{code}```\n"


LATENESS = """def priority(self, v, p):
    taxi = self.taxi[v]
    passenger = self.passenger[p]
    reach = taxi.arrival_time + self.distMatrix[taxi.start_pos][passenger.origin]
    return reach - passenger.arrTime
"""
FIRST_JOB_WAIT = """def priority(self, v, p):
    taxi = self.taxi[v]
    passenger = self.passenger[p]
    reach = taxi.arrival_time + self.distMatrix[taxi.start_pos][passenger.origin]
    return max(reach - passenger.arrTime, 0)
"""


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
