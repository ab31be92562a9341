"""Repositioning objectives in the objective language: the checker's verdicts on hostile and
malformed code, and the exact solve with the code's move costs (`reposition.objective`)."""

from __future__ import annotations

import pytest

from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.reposition.forecast import forecast_for
from modevolve.reposition.objective import (
    SEED_CODE,
    ObjectiveRebalancing,
    check_reposition,
    parse_reposition,
)
from modevolve.reposition.planner import RepositioningPlanner
from modevolve.reposition.policy import get_policy
from modevolve.scenarios import resolve_scenario
from modevolve.sim import simulate


def fn(body: str) -> str:
    return "def reposition_cost(self, i, j):\n" + "".join(f"    {ln}\n" for ln in body.split("\n"))


@pytest.mark.parametrize(
    ("code", "kind", "needle"),
    [
        ("import os\n" + fn("return 1"), "forbidden", "import of `os`"),
        (fn("return self.taxi[i]"), "unknown_name", "self.taxi"),
        (fn("return self.y[i, j]"), "unknown_name", "self.y"),
        (fn("return i.__class__"), "forbidden", "__class__"),
        (fn("return open('/etc/passwd')"), "forbidden", "open"),
        (fn("while True:\n    pass\nreturn 1"), "forbidden", "while"),
        (fn("s = 0\nfor k in range(10**9):\n    s += k\nreturn s"), "too_large", ""),
        (fn("return [i, j]"), "type", "return a number"),
        (fn("return float('nan')"), "type", "finite"),
        (fn("return 1e300 * 1e300"), "type", "finite"),
        (fn("x = 1"), "forbidden", "never returns"),
        ("def dynamic_obj_func(self):\n    return 1\n", "forbidden", "reposition_cost"),
        ("no code here at all", "extraction", "reposition_cost"),
        (fn("return self.distMatrix[i][j"), "syntax", ""),
    ],
)
def test_hostile_or_malformed_code_gets_a_one_line_verdict(
    code: str, kind: str, needle: str
) -> None:
    verdict = check_reposition(code)
    assert not verdict.ok and verdict.error_kind == kind, verdict.message
    assert needle in verdict.message and "\n" not in verdict.message


def test_the_assignment_checker_still_refuses_the_zone_names() -> None:
    from modevolve.objective_code import check_answer

    code = (
        "def dynamic_obj_func(self):\n    obj = self.forecast[1]\n"
        "    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n"
    )
    verdict = check_answer(code)
    assert verdict.error_kind == "unknown_name" and "self.forecast" in verdict.message


def test_a_fenced_answer_with_every_zone_name_passes() -> None:
    body = (
        "short = self.target[j] - self.supply[j] + self.freed[j] * 0 + self.idle[i] * 0\n"
        "late = self.time / self.window\n"
        "return self.distMatrix[i][j] - 10 * self.forecast[j] * short + 0 * late"
        " + 0 * self.shortfall"
    )
    answer = "Send taxis where demand is.\n```python\nimport math\n" + fn(body) + "```\n"
    assert check_reposition(answer).ok
    program = parse_reposition(answer)
    assert "def reposition_cost" in program.code and program.description.startswith("Send")


def _run(policy: object) -> object:
    sc = resolve_scenario("nyc", "S2")
    planner = RepositioningPlanner(GreedyDispatcher(), policy, forecast_for(sc))  # type: ignore[arg-type]
    return simulate(sc, planner, semantics="online")


def test_travel_time_cost_is_exactly_the_lp_policy() -> None:
    lp = _run(get_policy("lp"))
    code = _run(ObjectiveRebalancing(parse_reposition(SEED_CODE)))
    assert code.moves == lp.moves and code.total_wait_s == lp.total_wait_s  # type: ignore[attr-defined]
    assert len(lp.moves) > 0  # type: ignore[attr-defined]


def test_a_cost_above_the_shortfall_makes_no_move() -> None:
    never = _run(ObjectiveRebalancing(parse_reposition(fn("return self.shortfall + 1"))))
    assert len(never.moves) == 0  # type: ignore[attr-defined]


def test_a_failing_cost_at_a_step_raises_its_verdict() -> None:
    from modevolve.objective_code import ObjectiveCodeError

    bad = ObjectiveRebalancing(parse_reposition(fn("return 1 / (self.time - self.time)")))
    with pytest.raises(ObjectiveCodeError):
        _run(bad)


def test_the_repositioning_checker_accepts_exactly_its_zone_names() -> None:
    from modevolve.objective_code import check_code
    from modevolve.objective_code.allowlist import REPOSITION_ATTRS
    from modevolve.objective_code.interpret_values import SelfView
    from modevolve.reposition.objective import REPOSITION_ENTRY

    def accepted(name: str) -> bool:
        return check_reposition(fn(f"f = self.{name}\nreturn 1")).ok

    assert {n for n in SelfView.__slots__ if accepted(n)} == set(REPOSITION_ATTRS)
    assert check_code(fn("return self.time"), entry=REPOSITION_ENTRY).params == ("i", "j")
