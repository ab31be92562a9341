"""What level 1 does with an objective that fails at a step (`TwoLevelDispatcher(fallbacks=...)`):
the evolution falls back to the default objective and counts it; a user's objective file stops with
the verdict, whatever its kind; a steps folder stops at a step where every solve failed."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from modevolve.dispatch.assignment import canonical_objective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.two_level import ObjectiveRefused, TwoLevelDispatcher
from modevolve.objective_code import ObjectiveCodeError
from modevolve.objective_code.canonical import CanonicalObjective
from modevolve.objective_code.verdict import ERROR_KINDS
from tests.dispatch.test_assignment import random_problem

STATE = SimpleNamespace(step=3, time=900)


class Refusing:
    """An objective refused (with `kind`) on its first `refusals` compiles, default after (a
    round of level 1 in rounds that fails compiles twice: once to solve, once to fall back)."""

    name = "stub"
    origin = "objective.txt"

    def __init__(self, kind: str, refusals: int = 10**9) -> None:
        self.kind = kind
        self.left = refusals

    def canonical(self, problem: AssignmentProblem) -> CanonicalObjective:
        if self.left > 0:
            self.left -= 1
            raise ObjectiveCodeError.of(self.kind, f"a {self.kind} refusal.", 2)
        return canonical_objective(manual_objective("default"), problem)


def _problem() -> AssignmentProblem:
    # more passengers than taxis, so that level 1 in rounds takes several rounds
    return random_problem(np.random.default_rng(0), 2, 5)


@pytest.mark.parametrize("kind", ERROR_KINDS)
def test_every_verdict_kind_stops_a_users_objective(kind: str) -> None:
    dispatcher = TwoLevelDispatcher(Refusing(kind), fallbacks="error")
    with pytest.raises(ObjectiveRefused) as info:
        dispatcher.assign(STATE, _problem())  # type: ignore[arg-type]
    message = str(info.value)
    assert message.startswith("objective.txt: not usable at decision step 3 (t=900 s)")
    assert f"{kind}: line 2: a {kind} refusal" in message


@pytest.mark.parametrize("kind", ERROR_KINDS)
def test_the_evolution_falls_back_and_counts_it(kind: str) -> None:
    res = TwoLevelDispatcher(Refusing(kind)).assign(STATE, _problem())  # type: ignore[arg-type]
    default = TwoLevelDispatcher().assign(STATE, _problem())  # type: ignore[arg-type]
    assert res.fallback is not None and kind in res.fallback
    assert np.array_equal(res.taxi_of, default.taxi_of)


def test_a_steps_folder_stops_only_where_the_whole_step_failed() -> None:
    problem = _problem()
    partial = TwoLevelDispatcher(
        Refusing("too_large", refusals=2), level1_mode="rounds", fallbacks="error_whole_step"
    )
    res = partial.assign(STATE, problem)  # type: ignore[arg-type]
    assert res.info["rounds"] > 1 and res.fallback is not None  # its run fell back the same way
    whole = TwoLevelDispatcher(
        Refusing("too_large"), level1_mode="rounds", fallbacks="error_whole_step"
    )
    with pytest.raises(ObjectiveRefused, match="too_large: line 2"):
        whole.assign(STATE, problem)  # type: ignore[arg-type]
    with pytest.raises(ObjectiveRefused, match="too_large"):
        TwoLevelDispatcher(
            Refusing("too_large", refusals=2), level1_mode="rounds", fallbacks="error"
        ).assign(STATE, problem)  # type: ignore[arg-type]


def test_unknown_policy_is_refused() -> None:
    with pytest.raises(ValueError, match="fallbacks must be one of"):
        TwoLevelDispatcher(fallbacks="sometimes")
