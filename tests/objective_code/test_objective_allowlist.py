"""The allow-list declared once: every allowed example passes the whole pipeline, every forbidden
example is refused with its declared kind, and the interpreter's tables match the declarations."""

from __future__ import annotations

import textwrap

import pytest

from modevolve.objective_code import allowlist as al
from modevolve.objective_code import check_answer, check_code, interpret
from modevolve.objective_code.verdict import ObjectiveCodeError

HEAD = "def dynamic_obj_func(self):\n"
TAIL = "    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n"


def wrap(example: str) -> str:
    return HEAD + textwrap.indent(example, "    ") + "\n" + TAIL


ALLOWED = [
    pytest.param(entry.example, id=f"{section}:{entry.name}")
    for section, entries in al.SECTIONS.items()
    for entry in entries
]
FORBIDDEN = [
    pytest.param(f, example, id=f"{f.name}#{i}")
    for f in al.FORBIDDEN
    for i, example in enumerate(f.examples)
]


@pytest.mark.parametrize("example", ALLOWED)
def test_every_allowed_example_is_accepted(example: str) -> None:
    verdict = check_answer(wrap(example))
    assert verdict.ok, verdict.message


@pytest.mark.parametrize(("entry", "example"), FORBIDDEN)
def test_every_forbidden_example_is_refused(entry: al.Forbidden, example: str) -> None:
    verdict = check_answer(wrap(example))
    assert not verdict.ok, example
    assert verdict.error_kind == entry.kind, verdict.message
    if entry.static:
        with pytest.raises(ObjectiveCodeError):
            check_code(wrap(example))


def test_every_entry_has_words_and_an_example() -> None:
    for entries in al.SECTIONS.values():
        for entry in entries:
            assert entry.meaning.strip() and entry.example.strip(), entry
    for f in al.FORBIDDEN:
        assert f.reason.strip() and f.examples, f


def test_interpreter_tables_match_the_allow_list() -> None:
    interpret._verify_tables()
    assert set(interpret.BUILTIN_FUNCTIONS) == set(al.BUILTINS)
    assert set(interpret._GUROBI.members) == set(al.GUROBI_ATTRS)
    assert dict(interpret._GRB.members) == al.GRB_VALUES
    assert set(interpret._MATH.members) == {*al.MATH_FUNCS, *al.MATH_CONSTS}
    assert frozenset(al.SELF_ATTRS) == interpret._SELF_ATTRS
    assert set(interpret._MODEL_METHODS) == set(al.MODEL_METHODS)
    assert {*interpret._MAPPING_METHODS, *interpret._OTHER_METHODS} == set(al.METHODS)


def test_checker_uses_the_allow_list() -> None:
    from modevolve.objective_code import check

    assert check.SELF_ATTRS is al.SELF_ATTRS and check.BUILTINS is al.BUILTINS
    assert check.KEYWORDS is al.KEYWORDS and check.DANGEROUS is al.DANGEROUS
    assert check.Limits is al.Limits and check.DEFAULT_LIMITS is al.DEFAULT_LIMITS
    assert check.allowed_names() == (*al.MODULE_NAMES, *al.BUILTINS)


@pytest.mark.parametrize("name", al.BUILTINS)
def test_every_builtin_is_known_to_the_checker(name: str) -> None:
    check_code(wrap(f"f = {name}\nobj = 0"))


@pytest.mark.parametrize("name", al.MATH_FUNCS + al.MATH_CONSTS)
def test_every_math_member_is_known_to_the_checker(name: str) -> None:
    check_code(wrap(f"f = math.{name}\nobj = 0"))


@pytest.mark.parametrize(
    ("callee", "keyword"), [(c, k) for c, ks in al.KEYWORDS.items() for k in ks]
)
def test_declared_keywords_pass_the_checker(callee: str, keyword: str) -> None:
    target = {
        "setObjective": "self.model.setObjective",
        "max_": "gb.max_",
        "min_": "gb.min_",
        "quicksum": "gb.quicksum",
    }.get(callee, callee)
    check_code(wrap(f"x = {target}([1], {keyword}=1)\nobj = 0"))


def test_powers_up_to_the_limit() -> None:
    load = "gb.quicksum(self.y.sum(v, '*') ** {} for v in self.taxi)"
    assert check_answer(wrap("obj = " + load.format(al.MAX_POWER))).ok
    refused = check_answer(wrap("obj = " + load.format(al.MAX_POWER + 1)))
    assert refused.error_kind == "nonlinear"


@pytest.mark.parametrize(
    ("line", "named"),
    [
        ("x = self.model.addVar(vtype=GRB.BINARY, name='x')", "`self.model.addVar`"),
        ("x = self.model.addVars(3, vtype=GRB.BINARY)", "`self.model.addVars`"),
        ("x = gb.Model(name='m')", "`gb.Model`"),
        ("self.model.Params.MIPGap = 0.1", "`self.model.Params`"),
        ("x = sorted([1], key=abs)", "`key=`"),
    ],
)
def test_the_first_forbidden_thing_is_named(line: str, named: str) -> None:
    with pytest.raises(ObjectiveCodeError) as info:
        check_code(wrap(line + "\nobj = 0"))
    message = info.value.verdict.message_llm
    assert named in message, message
    if "addVar" in line:
        assert "vtype" not in message
