"""Shared fixtures: the shipped cities and a tiny hand-made city for hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from modevolve.cities import City, load_city

# Property tests: no per-example deadline (CI machines are shared and slow) and derandomised, so a
# run is reproducible and a red CI is a real failure, not an unlucky draw.
settings.register_profile(
    "modevolve",
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.load_profile("modevolve")


@pytest.fixture(scope="session")
def nyc() -> City:
    return load_city("nyc")


@pytest.fixture(scope="session")
def chicago() -> City:
    return load_city("chicago")


def tiny_city() -> City:
    """Three zones 1, 2, 3 with asymmetric integer travel times (seconds)."""
    tt = np.array([[0, 100, 200], [100, 0, 160], [200, 150, 0]], dtype=float)
    od = np.full((3, 3), 1.0) - np.eye(3)
    return City("tiny", (1, 2, 3), ("A", "B", "C"), tt, od, source="test")


@pytest.fixture(scope="session")
def tiny() -> City:
    return tiny_city()
