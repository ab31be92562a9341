"""Shared fixture: the planning state of NYC S2 (the released instance) at decision step 0."""

from __future__ import annotations

import pytest

from modevolve.prompts import state_at_step
from modevolve.scenarios import suite_scenario
from modevolve.sim import PlanningState


@pytest.fixture(scope="session")
def nyc_s2_step0() -> PlanningState:
    return state_at_step(suite_scenario("nyc", "S2"), 0)
