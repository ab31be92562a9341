"""The allow-list declared once: every allowed example passes the whole pipeline, every forbidden
example is refused with its declared kind, and the interpreter's tables match the declarations."""

from __future__ import annotations

import ast
import textwrap
from dataclasses import fields
from pathlib import Path

import pytest

from modevolve.objective_code import allowlist as al
from modevolve.objective_code import check, check_answer, check_body, check_code
from modevolve.objective_code import interpret_tables as tables
from modevolve.objective_code.context import PassengerInfo, TaxiInfo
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
    tables._verify_tables()
    assert set(tables.BUILTIN_FUNCTIONS) == set(al.BUILTINS)
    assert set(tables._GUROBI.members) == set(al.GUROBI_ATTRS)
    assert dict(tables._GRB.members) == al.GRB_VALUES
    assert set(tables._MATH.members) == {*al.MATH_FUNCS, *al.MATH_CONSTS}
    assert frozenset(al.SELF_ATTRS) | frozenset(al.REPOSITION_ATTRS) == tables.SELF_ATTR_SET
    assert set(tables._MODEL_METHODS) == set(al.MODEL_METHODS)
    assert {*tables.MAPPING_METHODS, *tables.OTHER_METHODS} == set(al.METHODS)
    assert {f.name for f in fields(TaxiInfo)} == set(al.TAXI_FIELDS)
    assert {f.name for f in fields(PassengerInfo)} == set(al.PASSENGER_FIELDS)


def test_checker_and_interpreter_read_one_allow_list() -> None:
    assert check.BUILTINS is al.BUILTINS and check.MODULE_NAMES is al.MODULE_NAMES
    assert check.OBJECTIVE_ENTRY.self_attrs is al.SELF_ATTRS
    assert check_body.KEYWORDS is al.KEYWORDS and check_body.DANGEROUS is al.DANGEROUS
    assert check_body.GUROBI_ATTRS is al.GUROBI_ATTRS and check_body.METHODS is al.METHODS
    assert tables.BUILTINS is al.BUILTINS and tables.SELF_ATTRS is al.SELF_ATTRS
    assert tables.TAXI_FIELDS is al.TAXI_FIELDS and tables.GUROBI_ATTRS is al.GUROBI_ATTRS
    assert check_body.allowed_names is al.allowed_names
    assert al.allowed_names() == (*al.MODULE_NAMES, *al.BUILTINS)


def test_no_module_redeclares_the_allow_list() -> None:
    """Outside allowlist.py a module-level name like an allow-list table is derived from it."""
    package = Path(al.__file__).parent
    declared = {n for n, _ in _assignments(package / "allowlist.py") if n.isupper()}
    for path in sorted(package.glob("*.py")):
        if path.name != "allowlist.py":
            for name, used in _assignments(path):
                if name.lstrip("_") in declared:
                    assert name.lstrip("_") in used, f"{path.name} redeclares {name}"


def _assignments(path: Path) -> list[tuple[str, set[str]]]:
    """(name, names its value reads) of each module-level assignment in `path`."""
    out = []
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign | ast.AnnAssign) and node.value is not None:
            used = {n.id for n in ast.walk(node.value) if isinstance(n, ast.Name)}
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            out.extend((t.id, used) for t in targets if isinstance(t, ast.Name))
    return out


def _accepted(line: str) -> bool:
    try:
        check_code(wrap(line + "\nobj = 0"))
    except ObjectiveCodeError:
        return False
    return True


#: Section -> (a line using one name, what the interpreter implements, what allowlist declares).
IMPLEMENTED: dict[str, tuple[str, set[str], set[str]]] = {
    "builtins": ("f = {}", set(tables.BUILTIN_FUNCTIONS), set(al.BUILTINS)),
    "gurobi": ("f = gb.{}", set(tables._GUROBI.members), set(al.GUROBI_ATTRS)),
    "GRB": ("f = GRB.{}", set(tables._GRB.members), set(al.GRB_ATTRS)),
    "math": ("f = math.{}", set(tables._MATH.members), {*al.MATH_FUNCS, *al.MATH_CONSTS}),
    "self": (
        "f = self.{}",
        set(tables.SelfView.__slots__) - (set(al.REPOSITION_ATTRS) - set(al.SELF_ATTRS)),
        set(al.SELF_ATTRS),
    ),
    "model": ("f = self.model.{}", set(tables._MODEL_METHODS), set(al.MODEL_METHODS)),
    "records and methods": (
        "f = self.taxi.{}",
        {
            *tables.MAPPING_METHODS,
            *tables.OTHER_METHODS,
            *(f.name for f in fields(TaxiInfo)),
            *(f.name for f in fields(PassengerInfo)),
        },
        {*al.METHODS, *al.TAXI_FIELDS, *al.PASSENGER_FIELDS},
    ),
}
#: Names no section allows.
OUTSIDERS = {"Model", "Var", "BINARY", "addVar", "optimize", "eval", "iter", "map", "gamma", "x"}


@pytest.mark.parametrize("section", list(IMPLEMENTED))
def test_checker_accepts_exactly_what_the_interpreter_implements(section: str) -> None:
    template, implemented, declared = IMPLEMENTED[section]
    accepted = {n for n in implemented | declared | OUTSIDERS if _accepted(template.format(n))}
    assert accepted == implemented


def test_every_free_name_the_checker_accepts_resolves_in_the_interpreter() -> None:
    imports = (
        f"from gurobipy import {', '.join(al.GUROBI_ATTRS)}\n"
        f"from math import {', '.join(al.MATH_FUNCS + al.MATH_CONSTS)}\n"
        "import gurobipy as grb\nimport math as m\n"
    )
    kinds = {
        kind
        for code in (wrap("obj = 0"), imports + wrap("obj = 0"))
        for kind in check_code(code).globals.values()
        if kind != "self"
    }
    members = {f"math.{n}" for n in al.MATH_FUNCS + al.MATH_CONSTS}
    members |= {f"gurobi.{a}" for a in al.GUROBI_ATTRS if a != "GRB"}
    assert kinds >= {f"builtin.{b}" for b in al.BUILTINS} | members
    for kind in kinds:
        assert tables.global_value(kind) is not None, kind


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
