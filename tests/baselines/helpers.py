"""Small cities, scenarios and strategies shared by the baseline tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from modevolve.cities import City
from modevolve.scenarios import Request, Scenario, Vehicle


def three_zone_city() -> City:
    """Zones 1, 2, 3 with asymmetric travel times (the suite's `tiny` city)."""
    tt = np.array([[0, 100, 200], [100, 0, 160], [200, 150, 0]], dtype=float)
    return City("tiny", (1, 2, 3), ("A", "B", "C"), tt, np.ones((3, 3)) - np.eye(3), source="test")


def two_zone_city() -> City:
    """Zones 1 and 2, 100 s apart (10 s within a zone)."""
    tt = np.array([[10.0, 100.0], [100.0, 10.0]])
    return City("two", (1, 2), ("A", "B"), tt, np.ones((2, 2)), source="test")


@st.composite
def small_scenarios(draw, city: City, max_p: int = 10, max_c: int = 4, horizon: int = 900):
    """Random small scenarios on `city`: any OD pairs, request times in [0, horizon), taxis at
    any zone and available time (some late)."""
    z = city.zone_ids
    n_p = draw(st.integers(0, max_p))
    n_c = draw(st.integers(1, max_c))
    reqs = tuple(
        Request(
            i,
            draw(st.sampled_from(z)),
            draw(st.sampled_from(z)),
            draw(st.integers(0, horizon - 1)),
        )
        for i in range(n_p)
    )
    vehs = tuple(
        Vehicle(i, draw(st.sampled_from(z)), draw(st.sampled_from([0, 0, 0, 120, 700])))
        for i in range(n_c)
    )
    return Scenario(city, reqs, vehs, horizon)
