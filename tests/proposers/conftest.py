"""Shared fixtures: a planning state (NYC S2, step 0) and a factory of proposal requests."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from modevolve.prompts import ParentInfo, build_prompt, state_at_step
from modevolve.proposers import ProposalRequest
from modevolve.scenarios import suite_scenario
from modevolve.sim import PlanningState

MakeRequest = Callable[..., ProposalRequest]


@pytest.fixture(scope="session")
def state() -> PlanningState:
    return state_at_step(suite_scenario("nyc", "S2"), 0)


@pytest.fixture(scope="session")
def make_request(state: PlanningState) -> MakeRequest:
    prompts: dict[str, object] = {}

    def make(
        operator: str = "W1",
        parent: ParentInfo | None = None,
        individual: int = 0,
        step: int = 0,
        sample: int = 0,
        rng_seed: int = 0,
    ) -> ProposalRequest:
        # The offline proposer does not read the prompt text: one prompt per operator suffices.
        if operator not in prompts:
            example = parent or ParentInfo("def dynamic_obj_func(self):\n    pass\n")
            prompts[operator] = build_prompt(
                state, operator=operator, parent=example if operator != "W1" else None
            )
        return ProposalRequest(
            prompts[operator], state, operator, parent, individual, step, sample, rng_seed
        )

    return make
