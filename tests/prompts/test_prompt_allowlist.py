"""What the prompt tells the LLM it may write is what the checker accepts; the authors' restored
instructions; the parent's steps within the token budget; the feedback's quoted lines."""

from __future__ import annotations

import re
import textwrap

import pytest

from modevolve.objective_code import allowlist as al
from modevolve.objective_code import check_answer
from modevolve.prompts import (
    DEFAULT_OBJECTIVE_CODE,
    Feedback,
    ParentInfo,
    ParentStep,
    build_prompt,
    estimate_tokens,
)
from modevolve.prompts.blocks import (
    data_block,
    feedback_block,
    format_block,
    may_write_section,
    model_block,
    operator_block,
    parent_block,
    quote_lines,
    restriction_block,
    sys_block,
)
from modevolve.sim import PlanningState

HEAD = "def dynamic_obj_func(self):\n"
TAIL = "    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n"


def wrap(example: str) -> str:
    return HEAD + textwrap.indent(example, "    ") + "\n" + TAIL


SHOWN = [
    pytest.param(e, id=f"{section}:{e.name}")
    for section, entries in al.SECTIONS.items()
    for e in al.shown(entries)
]


@pytest.mark.parametrize("entry", SHOWN)
def test_what_the_prompt_allows_passes(entry: al.Allowed) -> None:
    """Every entry the prompt lists as allowed is there in its words, and its example passes."""
    assert entry.meaning in restriction_block()
    assert check_answer(wrap(entry.example)).ok


@pytest.mark.parametrize("entry", al.FORBIDDEN, ids=lambda f: f.name)
def test_what_the_prompt_forbids_is_refused(entry: al.Forbidden) -> None:
    text = may_write_section().split("What you must not write:")[1]
    assert f"- {entry.name}: {entry.reason}." in text
    for example in entry.examples:
        assert check_answer(wrap(example)).error_kind == entry.kind


def test_hidden_leniencies_are_not_advertised() -> None:
    text = restriction_block() + format_block()
    for section in al.SECTIONS.values():
        for e in section:
            if not e.shown:
                assert e.meaning not in text
    for word in ("INFINITY", "update", "print"):
        assert re.search(rf"\b{word}\b", text) is None, word


def test_the_prompt_examples_are_accepted() -> None:
    """The concrete code the rules show (waiting time, penalty, keys) passes the checker."""
    wait = (
        "obj = gb.quicksum(self.y[v, p] * max(self.taxi[v].arrival_time + "
        "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] - "
        "self.passenger[p].arrTime, 0) for v in self.taxi for p in self.passenger)"
    )
    penalty = (
        "obj = gb.quicksum(self.y[v, p] * (1 if self.taxi[v].arrival_time > "
        "self.passenger[p].arrTime else 0) for v in self.taxi for p in self.passenger)"
    )
    ids = "obj = gb.quicksum(self.y[self.taxi[v].id, p] for v in self.taxi for p in self.passenger)"
    for code in (wait, penalty, ids):
        assert check_answer(wrap(code)).ok, code
    text = restriction_block()
    assert "y[v,p] * max(param1 - param2, 0)" in text
    assert "max(taxi_arrival - passenger_time, 0)" in text
    assert "(1 if self.taxi[v].arrival_time > self.passenger[p].arrTime else 0)" in text
    assert check_answer(DEFAULT_OBJECTIVE_CODE).ok


def test_restriction_states_the_rules_in_the_llms_terms() -> None:
    text = restriction_block()
    for needle in (
        "setObjective is the only model call",
        "no new variables, constraints or solver settings",
        "Names available without any import (import nothing): gb (gurobipy), gp (gurobipy too), "
        "GRB (gb.GRB), math (Python's math module)",
        f"powers of an expression with variables up to {al.MAX_POWER}",
        ".index is a position in the batch, never a key",
        "No big-M",
        f"{al.DEFAULT_LIMITS.max_source_chars} characters",
    ):
        assert needle in text, needle


def test_format_and_data_and_model_agree_with_the_allow_list() -> None:
    fmt = format_block()
    assert "Do not import anything: gb, gp, GRB and math are already available" in fmt
    assert "no def, class or lambda" in fmt and "self.model.setObjective" in fmt
    for e in (*al.TAXI_MEMBERS, *al.PASSENGER_MEMBERS):
        assert f"{e.name}: int  # {e.meaning}" in model_block()
        assert f"{e.name} ({e.meaning})" in data_block()
    assert f"self.M = {al.DEFAULT_M}" in model_block()


def test_restored_instructions() -> None:
    assert "Ensure full utilization of taxis" in sys_block()
    assert "utilize idle taxis more" in operator_block("W2")
    assert "utilize idle taxis more" in operator_block("W3")
    assert "current and potential future taxi arrival time" in operator_block("W3")
    assert "total waiting time of its passengers in seconds" in sys_block()


def _steps(n: int, same: bool = False) -> tuple[ParentStep, ...]:
    def code(k: int) -> str:
        weight = 1 if same else 10 * k + 1
        return (
            "def dynamic_obj_func(self):\n"
            f"    cost1 = {weight} * gb.quicksum(self.y[v, p] for v in self.taxi "
            "for p in self.passenger)\n"
            "    self.model.setObjective(cost1, gb.GRB.MINIMIZE)"
        )

    return tuple(ParentStep(k, 300 * k, True, code(k), f"desc {k}") for k in range(n))


def test_parent_shows_every_step_and_its_verdict() -> None:
    steps = (
        *_steps(2),
        ParentStep(2, 600, False, None, "", "syntax: Python syntax error"),
        ParentStep(3, 900, False, "def dynamic_obj_func(self):\n    pass", "", "no call"),
    )
    text = parent_block(ParentInfo("x", 5400.0, "", n_passengers=30, steps=steps))
    assert "total passenger wait 5400 s over 30 passengers (mean 3.00 min)" in text
    assert "### Step 0 (t = 0 s): accepted" in text and "### Step 1 (t = 300 s): accepted" in text
    assert "cost1 = 1 *" in text and "cost1 = 11 *" in text and "desc 1" in text
    assert "### Step 2 (t = 600 s): refused (syntax: Python syntax error)" in text
    assert "no objective code could be read" in text
    assert "refused (no call); the default objective was used instead" in text
    assert "omitted" not in text


def test_parent_repeats_are_short() -> None:
    text = parent_block(ParentInfo("x", 1.0, steps=_steps(3, same=True)))
    assert text.count("```python") == 1
    assert "The same objective as at step 0." in text and "at step 1." in text


def test_parent_budget_drops_the_oldest_steps_first() -> None:
    steps = _steps(6)
    full = parent_block(ParentInfo("x", 1.0, steps=steps), token_budget=10**6)
    assert "omitted" not in full
    budget = estimate_tokens(full) // 2
    text = parent_block(ParentInfo("x", 1.0, steps=steps), token_budget=budget)
    assert estimate_tokens(text) <= budget
    m = re.search(
        r"\(steps 0\.\.(\d) of the parent omitted to stay within about (\d+) tokens\)", text
    )
    assert m is not None and int(m.group(2)) == budget
    last_dropped = int(m.group(1))
    for k in range(last_dropped + 1):
        assert f"### Step {k} " not in text
    for k in range(last_dropped + 1, 6):
        assert f"### Step {k} " in text
    # the newest step is always shown, even over budget
    tiny = parent_block(ParentInfo("x", 1.0, steps=steps), token_budget=1)
    assert "### Step 5 " in tiny and "### Step 4 " not in tiny and "steps 0..4" in tiny


def test_parent_budget_rerenders_a_kept_repeat_in_full() -> None:
    steps = _steps(4, same=True)
    text = parent_block(ParentInfo("x", 1.0, steps=steps), token_budget=1)
    assert "### Step 3 " in text and "```python" in text and "The same objective" not in text


def test_parent_without_steps_or_scale() -> None:
    text = parent_block(ParentInfo("def f(): pass", 1234.0))
    assert "Fitness of the parent: total passenger wait 1234 s; lower is better." in text
    assert "def f(): pass" in text
    text = parent_block(ParentInfo("c", 1200.0, mean_wait_min=2.5))
    assert "total passenger wait 1200 s (mean 2.50 min); lower is better" in text


def test_feedback_quotes_the_rejected_lines() -> None:
    code = "def dynamic_obj_func(self):\n    x = self.model.addVar()\n    obj = x\n    pass"
    fb = Feedback("`self.model.addVar` is not allowed", 2, code)
    text = feedback_block(fb)
    assert "line 2: `self.model.addVar` is not allowed" in text
    assert "  1 | def dynamic_obj_func(self):" in text
    assert "> 2 |     x = self.model.addVar()" in text
    assert "  3 |     obj = x" in text and "pass" not in text
    assert "line 2" in feedback_block(Feedback("m", 2)) and "|" not in feedback_block(
        Feedback("m", 2)
    )
    assert "|" not in feedback_block(Feedback("m", None, code))
    assert "|" not in feedback_block(Feedback("m", 9, code))
    assert (
        quote_lines(code, 1)
        == "> 1 | def dynamic_obj_func(self):\n  2 |     x = self.model.addVar()"
    )


def test_token_estimates(nyc_s2_step0: PlanningState) -> None:
    parent = ParentInfo(DEFAULT_OBJECTIVE_CODE, None)
    prompt = build_prompt(nyc_s2_step0, operator="W2", parent=parent, feedback="bad")
    counts = prompt.token_estimates()
    assert list(counts) == list(prompt.blocks)
    assert all(n > 0 for n in counts.values())
    assert counts["sys"] == estimate_tokens(prompt.system)
    assert abs(sum(counts.values()) - estimate_tokens(prompt.user + prompt.system)) <= 10
    assert estimate_tokens("") == 0 and estimate_tokens("abcde") == 2
