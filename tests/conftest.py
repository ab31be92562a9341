"""Shared fixtures: the shipped cities and a tiny hand-made city for hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from modevolve.cities import City, load_city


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
