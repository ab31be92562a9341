"""What objective code may write, declared once (appendix "Gurobi format restriction").

The checker (`check.py`, `check_body.py`) accepts exactly the names, attributes, calls and
constructs declared here; the interpreter's tables (`interpret_tables.py`) and the vectoriser are
built from or verified against them; and the prompt's "what you may write" section
(`prompts/blocks.py`) is generated from the same entries, each with the words the LLM reads.
Every entry carries an example: tests check that every example of an allowed entry passes the
whole pipeline and every example of a forbidden one is refused, so the checker, the interpreter
and the prompt cannot drift apart.

Examples are statements of the function body that leave the objective in `obj`; the tests wrap
them in `def dynamic_obj_func(self):` ... `self.model.setObjective(obj, gb.GRB.MINIMIZE)`.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from modevolve.objective_code.context import DEFAULT_M
from modevolve.objective_code.step_fields import Record, fields_of

_VP = "for v in self.taxi for p in self.passenger"
_T = TypeVar("_T")
_MISSING = object()

#: The function an answer defines (the paper's blueprint).
FUNCTION_NAME = "dynamic_obj_func"


@dataclass(frozen=True, slots=True)
class Allowed:
    """One thing the code may write: `name` as written, its `meaning` for the LLM, an `example`
    (body statements leaving the objective in `obj`), and whether the prompt lists it (`shown`;
    a tolerated leniency such as a dropped `print` is accepted but not advertised)."""

    name: str
    meaning: str
    example: str
    shown: bool = True


@dataclass(frozen=True, slots=True)
class Constant(Allowed):
    """An allowed constant and its `value` in the interpreter and the vectoriser."""

    value: float = 0.0


@dataclass(frozen=True, slots=True)
class Forbidden:
    """One thing the code must not write: `name`, the `reason` and what to write instead (for
    the LLM), examples the pipeline refuses, and the verdict kind they get (`kind`; refusals
    of the static checker are `forbidden` or `unknown_name`, those found while building the
    objective `nonlinear` or `type`)."""

    name: str
    reason: str
    examples: tuple[str, ...]
    kind: str = "forbidden"

    @property
    def static(self) -> bool:
        """Refused by the static checker (before anything is built)."""
        return self.kind in ("forbidden", "unknown_name")


def names(entries: tuple[Allowed, ...]) -> tuple[str, ...]:
    """The names of `entries`, in order, without repeats."""
    return tuple(dict.fromkeys(a.name for a in entries))


# ------------------------------------------------------------------------------------------------
# free names


#: Free name -> what it denotes (the interpreter's kinds); nothing has to be imported.
MODULE_NAMES: dict[str, str] = {
    "self": "self",
    "gb": "gurobi",
    "gp": "gurobi",
    "GRB": "GRB",
    "math": "math",
}
#: The kinds of free names that denote a namespace (written `name.attribute`).
NAMESPACE_KINDS: tuple[str, ...] = ("self", "gurobi", "GRB", "math")


def resolve_kind(kind: str, namespaces: Mapping[str, _T], member: Callable[[str, str], _T]) -> _T:
    """What a free name of `kind` denotes: `namespaces[kind]` for a namespace kind there, else
    `member(space, name)` for a member kind such as "builtin.sum" or "math.sqrt"."""
    if kind in namespaces:
        return namespaces[kind]
    space, _, name = kind.partition(".")
    return member(space, name)


MODULES: tuple[Allowed, ...] = (
    Allowed(
        "gb",
        "gurobipy",
        "obj = gb.quicksum(self.y[v, p] " + _VP + ")",
    ),
    Allowed("gp", "gurobipy too", "obj = gp.quicksum(self.y[v, p] " + _VP + ")"),
    Allowed("GRB", "gb.GRB", "obj = 0 if GRB.MINIMIZE else 1"),
    Allowed("math", "Python's math module", "obj = math.pi"),
)

# ------------------------------------------------------------------------------------------------
# the model: self.* and the records of taxis and passengers


SELF_MEMBERS: tuple[Allowed, ...] = (
    Allowed(
        "self.y",
        "self.y[v, p]: the binary decision variable, 1 when passenger p is assigned to taxi v; "
        "keyed by (taxi id, passenger id), the keys of self.taxi and self.passenger",
        "obj = gb.quicksum(self.y[v, p] " + _VP + ")",
    ),
    Allowed(
        "self.distMatrix",
        "self.distMatrix[o][d]: travel time in seconds from zone id o to zone id d",
        "obj = gb.quicksum(self.y[v, p] * self.distMatrix[self.taxi[v].start_pos]"
        "[self.passenger[p].origin] " + _VP + ")",
    ),
    Allowed(
        "self.taxi",
        "self.taxi: dict, taxi id -> taxi record (loop over it, or .keys()/.values()/.items())",
        "obj = gb.quicksum(self.y[v, p] * t.arrival_time for v, t in self.taxi.items() "
        "for p in self.passenger)",
    ),
    Allowed(
        "self.passenger",
        "self.passenger: dict, passenger id -> passenger record",
        "obj = gb.quicksum(self.y[v, p] * r.arrTime for p, r in self.passenger.items() "
        "for v in self.taxi)",
    ),
    Allowed(
        "self.M",
        f"self.M: the number {DEFAULT_M}, the blueprint's big-M constant. There are no "
        "constraints to put it in, so it can only serve as a (very large) weight",
        "obj = gb.quicksum(self.y[v, p] " + _VP + ") / self.M",
    ),
    Allowed(
        "self.model",
        "self.model: only for the final call self.model.setObjective(objective, gb.GRB.MINIMIZE)",
        "obj = 0",
    ),
)
SELF_ATTRS: tuple[str, ...] = tuple(n.removeprefix("self.") for n in names(SELF_MEMBERS))

_RZ = "for i in self.idle for j in self.target"
#: What `self` offers a repositioning objective (`def reposition_cost(self, i, j):`, issue 24;
#: `modevolve.reposition.objective`): the step's zones, not its taxis and passengers. Kept
#: apart from SELF_MEMBERS so the assignment prompt and checker are unchanged.
REPOSITION_MEMBERS: tuple[Allowed, ...] = (
    Allowed(
        "self.distMatrix",
        "self.distMatrix[o][d]: travel time in seconds from zone id o to zone id d",
        "c = self.distMatrix[i][j]",
    ),
    Allowed(
        "self.forecast",
        "self.forecast[z]: expected requests from zone id z over the next window",
        "c = -self.forecast[j]",
    ),
    Allowed(
        "self.idle",
        "self.idle[z]: idle taxis in zone id z that may be moved now",
        "c = self.idle[i]",
    ),
    Allowed(
        "self.supply",
        "self.supply[z]: taxis counted in zone id z (idle, driving to it, not yet free there)",
        "c = self.supply[j]",
    ),
    Allowed(
        "self.target",
        "self.target[z]: the taxis zone id z should have for its forecast",
        "c = self.target[j] - self.supply[j]",
    ),
    Allowed(
        "self.freed",
        "self.freed[z]: busy taxis that drop off in zone id z within the window",
        "c = self.freed[j]",
    ),
    Allowed("self.time", "self.time: the decision time in seconds", "c = self.time"),
    Allowed("self.window", "self.window: the forecast window in seconds", "c = self.window"),
    Allowed(
        "self.shortfall",
        "self.shortfall: the cost of leaving one taxi of a zone's target uncovered; a move "
        "costing more is never made",
        "c = self.shortfall",
    ),
)
REPOSITION_ATTRS: tuple[str, ...] = tuple(
    n.removeprefix("self.") for n in names(REPOSITION_MEMBERS)
)

_TAXI = "obj = gb.quicksum(self.y[v, p] * self.taxi[v].{} " + _VP + ")"
_PASS = "obj = gb.quicksum(self.y[v, p] * self.passenger[p].{} " + _VP + ")"


def _record_members(record: Record, example: str) -> tuple[Allowed, ...]:
    """A record's members from the step's field table: the data fields, the id, then `index`
    (its position in the batch, not a field of the step)."""
    fields = sorted(fields_of(record), key=lambda f: f.name == "id")
    members = [Allowed(f.name, f.meaning, example.format(f.name)) for f in fields]
    index = "its position 0, 1, 2, ... in this batch: a number, not a key"
    return (*members, Allowed("index", index, example.format("index")))


TAXI_MEMBERS: tuple[Allowed, ...] = _record_members("taxi", _TAXI)
PASSENGER_MEMBERS: tuple[Allowed, ...] = _record_members("passenger", _PASS)
TAXI_FIELDS: tuple[str, ...] = names(TAXI_MEMBERS)
PASSENGER_FIELDS: tuple[str, ...] = names(PASSENGER_MEMBERS)

MODEL_MEMBERS: tuple[Allowed, ...] = (
    Allowed(
        "setObjective",
        "self.model.setObjective(objective, gb.GRB.MINIMIZE): the one model call, at the end",
        "obj = 0",
    ),
    Allowed("update", "a no-op", "obj = 0\nself.model.update()", shown=False),
)
MODEL_METHODS: tuple[str, ...] = names(MODEL_MEMBERS)

# ------------------------------------------------------------------------------------------------
# gurobipy, math and the builtins


GUROBI_MEMBERS: tuple[Allowed, ...] = (
    Allowed(
        "quicksum",
        "gb.quicksum(...): sum of expressions with variables",
        "obj = gb.quicksum(self.y[v, p] " + _VP + ")",
    ),
    Allowed(
        "max_",
        "gb.max_(expr, 0) or gb.max_([e1, e2], constant=c): maximum of expressions with variables",
        "obj = gb.quicksum(gb.max_(gb.quicksum(self.y[v, p] for p in self.passenger) - 2, 0) "
        "for v in self.taxi)",
    ),
    Allowed(
        "min_",
        "gb.min_(...): minimum of expressions with variables",
        "obj = gb.quicksum(gb.min_(gb.quicksum(self.y[v, p] for p in self.passenger), 1) "
        "for v in self.taxi)",
    ),
    Allowed(
        "abs_",
        "gb.abs_(expr): absolute value of an expression with variables",
        "obj = gb.quicksum(gb.abs_(gb.quicksum(self.y[v, p] for p in self.passenger) - 1) "
        "for v in self.taxi)",
    ),
    Allowed(
        "LinExpr",
        "gb.LinExpr(): an empty expression to add terms to with +=",
        "obj = gb.LinExpr()\nfor v in self.taxi:\n    for p in self.passenger:\n"
        "        obj += self.y[v, p]",
    ),
    Allowed(
        "QuadExpr",
        "gb.QuadExpr(): the same, for quadratic terms",
        "obj = gb.QuadExpr()\nfor v in self.taxi:\n    obj += self.y.sum(v, '*') ** 2",
    ),
    Allowed("GRB", "gb.GRB (or GRB) with its constants", "obj = 0 if gb.GRB.MINIMIZE else 1"),
)
GUROBI_ATTRS: tuple[str, ...] = names(GUROBI_MEMBERS)

#: The senses of setObjective (the values of GRB.MINIMIZE and GRB.MAXIMIZE).
GRB_MINIMIZE = 1
GRB_MAXIMIZE = -1


def objective_sense(
    args: list[Any], kwargs: Mapping[str, Any], line: int, notes: list[str]
) -> int | None:
    """The sense of `setObjective(expr, sense)` (minimising, with a note, when none is given);
    None when it is neither GRB.MINIMIZE nor GRB.MAXIMIZE."""
    sense = args[1] if len(args) == 2 else kwargs.get("sense", _MISSING)
    if sense is _MISSING:
        notes.append(f"line {line}: no sense given to setObjective; minimising (Gurobi's default)")
        return GRB_MINIMIZE
    if type(sense) is not int or sense not in (GRB_MINIMIZE, GRB_MAXIMIZE):
        return None
    return sense


GRB_MEMBERS: tuple[Constant, ...] = (
    Constant("MINIMIZE", "GRB.MINIMIZE (the sense to use)", "obj = 0", value=GRB_MINIMIZE),
    Constant(
        "MAXIMIZE",
        "GRB.MAXIMIZE (accepted, but the objective is a cost: minimize it)",
        "obj = 0 if gb.GRB.MAXIMIZE else 1",
        value=GRB_MAXIMIZE,
    ),
    Constant(
        "INFINITY", "a large number", "obj = 0 if GRB.INFINITY else 1", shown=False, value=1e100
    ),
)
GRB_ATTRS: tuple[str, ...] = names(GRB_MEMBERS)
#: GRB constant -> its value (interpreter and vectoriser).
GRB_VALUES: dict[str, float] = {c.name: c.value for c in GRB_MEMBERS}

MATH_FUNCS = (
    "sqrt", "exp", "log", "log2", "log10", "log1p", "ceil", "floor", "trunc", "pow", "fabs",
    "sin", "cos", "tan", "atan", "atan2", "tanh", "hypot", "isclose", "isfinite", "copysign",
)  # fmt: skip
MATH_CONSTS = ("pi", "e", "inf", "tau")
#: math constant -> its value (interpreter and vectoriser).
MATH_CONST_VALUES: dict[str, float] = {n: float(vars(math)[n]) for n in MATH_CONSTS}
MATH_MEMBERS: tuple[Allowed, ...] = (
    Allowed(
        "math functions",
        "math." + ", math.".join(MATH_FUNCS) + ": of parameters only",
        "obj = gb.quicksum(self.y[v, p] * math.sqrt(1 + self.passenger[p].arrTime) " + _VP + ")",
    ),
    Allowed("math constants", "math." + ", math.".join(MATH_CONSTS), "obj = math.pi + math.e"),
)

#: Builtin -> (meaning, example); `print` is accepted and ignored, not advertised.
BUILTIN_MEMBERS: tuple[Allowed, ...] = (
    Allowed(
        "sum",
        "sum(...) of numbers or costs, as in sum(w * c for w, c in zip(weights, costs))",
        "obj = sum(self.y[v, p] " + _VP + ")",
    ),
    Allowed(
        "max",
        "max(...) of parameters only (gb.max_ with variables)",
        "obj = gb.quicksum(self.y[v, p] * max(self.taxi[v].arrival_time - "
        "self.passenger[p].arrTime, 0) " + _VP + ")",
    ),
    Allowed("min", "min(...) of parameters only (gb.min_ with variables)", "obj = min(1, 2)"),
    Allowed("abs", "abs(...) of parameters only (gb.abs_ with variables)", "obj = abs(-1)"),
    Allowed("len", "len", "obj = len(self.taxi) + len(self.passenger)"),
    Allowed("range", "range", "obj = sum(i for i in range(3))"),
    Allowed("zip", "zip", "obj = sum(w * c for w, c in zip([1, 2], [3, 4]))"),
    Allowed("enumerate", "enumerate", "obj = sum(i for i, v in enumerate(self.taxi))"),
    Allowed("float", "float", "obj = float(1)"),
    Allowed("int", "int", "obj = int(2.5)"),
    Allowed("round", "round", "obj = round(2.5)"),
    Allowed("sorted", "sorted(...) without key= (reverse=True is fine)", "obj = sorted([3, 1])[0]"),
    Allowed("list", "list", "obj = len(list(self.taxi))"),
    Allowed("tuple", "tuple", "obj = len(tuple(self.passenger))"),
    Allowed("dict", "dict", "obj = len(dict(self.taxi))"),
    Allowed("set", "set", "obj = len(set(t.start_pos for t in self.taxi.values()))"),
    Allowed("any", "any", "obj = int(any(t.arrival_time > 0 for t in self.taxi.values()))"),
    Allowed("all", "all", "obj = int(all(t.arrival_time >= 0 for t in self.taxi.values()))"),
    Allowed("pow", "pow(x, n), as x ** n", "obj = pow(2, 3)"),
    Allowed("reversed", "reversed", "obj = list(reversed([1, 2]))[0]"),
    Allowed("bool", "bool", "obj = int(bool(1))"),
    Allowed("print", "ignored", "print('cost')\nobj = 0", shown=False),
)
BUILTINS: tuple[str, ...] = names(BUILTIN_MEMBERS)

METHOD_MEMBERS: tuple[Allowed, ...] = (
    Allowed(
        "keys", ".keys() of self.taxi, self.passenger and dicts", "obj = len(self.taxi.keys())"
    ),
    Allowed("values", ".values()", "obj = sum(t.arrival_time for t in self.taxi.values())"),
    Allowed("items", ".items()", "obj = sum(t.arrival_time for v, t in self.taxi.items())"),
    Allowed("get", ".get(key, default)", "d = {1: 2}\nobj = d.get(3, 0)"),
    Allowed("append", ".append(x) of a local list", "xs = []\nxs.append(1)\nobj = xs[0]"),
    Allowed("extend", ".extend(xs) of a local list", "xs = []\nxs.extend([1, 2])\nobj = xs[1]"),
    Allowed(
        "sum",
        "self.y.sum(v, '*'): sum of taxi v's variables (self.y.sum('*', p): passenger p's)",
        "obj = gb.quicksum(self.y.sum(v, '*') ** 2 for v in self.taxi)",
    ),
)
METHODS: tuple[str, ...] = names(METHOD_MEMBERS)

#: Keyword arguments accepted per callee (any other keyword is refused).
KEYWORDS: dict[str, frozenset[str]] = {
    "setObjective": frozenset({"sense", "expr"}),
    "sorted": frozenset({"reverse"}),
    "enumerate": frozenset({"start"}),
    "zip": frozenset({"strict"}),
    "round": frozenset({"ndigits"}),
    "max_": frozenset({"constant"}),
    "min_": frozenset({"constant"}),
    "sum": frozenset({"start"}),
    "max": frozenset({"default"}),
    "min": frozenset({"default"}),
    "quicksum": frozenset(),
}

# ------------------------------------------------------------------------------------------------
# constructs and limits


@dataclass(frozen=True, slots=True)
class Limits:
    """Caps on source, syntax tree and work. Defaults fit the paper's objectives with margin."""

    max_source_chars: int = 20_000
    max_ast_nodes: int = 8_000
    max_ast_depth: int = 60
    max_comprehension_nesting: int = 3
    max_loop_nesting: int = 5
    max_iterations: int = 500_000
    max_seconds: float = 30.0
    max_container: int = 1_000_000
    max_str: int = 100_000
    max_int_bits: int = 4_096
    max_terms: int = 2_000_000


DEFAULT_LIMITS = Limits()
#: The highest power of an expression with variables (Gurobi objectives are at most quadratic);
#: the solver algebra enforces it.
MAX_POWER = 2

#: Binary operators (`+ - * / // % **`) and statements that need no further check.
BINOPS: tuple[type[ast.operator], ...] = (
    ast.Add, ast.Sub, ast.Mult, ast.Div, ast.FloorDiv, ast.Mod, ast.Pow,
)  # fmt: skip
SIMPLE_STMTS: tuple[type[ast.stmt], ...] = (ast.Pass, ast.Break, ast.Continue)

CONSTRUCTS: tuple[Allowed, ...] = (
    Allowed(
        "assignments",
        "local variables: =, +=, -=, *=, tuple unpacking (a, b = ...)",
        "a, b = 1, 2\nobj = gb.LinExpr()\nobj += a * b",
    ),
    Allowed(
        "for loops",
        f"for over self.taxi, self.passenger, .items(), range(...) or local lists (at most "
        f"{DEFAULT_LIMITS.max_loop_nesting} nested), with break/continue",
        "obj = 0\nfor v in self.taxi:\n    for p in self.passenger:\n"
        "        if self.passenger[p].arrTime < 0:\n            continue\n"
        "        obj += self.y[v, p]",
    ),
    Allowed(
        "if/elif/else",
        "if/elif/else statements and `x if cond else y` on parameters only",
        "obj = gb.quicksum((2 if self.taxi[v].arrival_time > 0 else 1) * self.y[v, p] " + _VP + ")",
    ),
    Allowed(
        "comprehensions",
        f"list/dict/set comprehensions and generator expressions with `if` filters (at most "
        f"{DEFAULT_LIMITS.max_comprehension_nesting} nested)",
        "late = {p: r.arrTime for p, r in self.passenger.items()}\n"
        "obj = gb.quicksum(self.y[v, p] * late[p] " + _VP + " if late[p] >= 0)",
    ),
    Allowed(
        "local lists and dicts",
        "local lists and dicts: [..], {..}, xs[i], d[k] = x, .append, .extend, .get",
        "costs = {}\ncosts['n'] = gb.quicksum(self.y[v, p] " + _VP + ")\nobj = costs['n']",
    ),
    Allowed(
        "arithmetic",
        f"+ - * / // % ** and comparisons; products of two variables (y[v, p] * y[v, q]) and "
        f"squares of expressions (** {MAX_POWER}) are fine",
        "obj = gb.quicksum(self.y[v, p] * self.y[v, q] for v in self.taxi "
        "for p in self.passenger for q in self.passenger if p < q)",
    ),
)

# ------------------------------------------------------------------------------------------------
# what is refused, in the LLM's terms


_SUM = "gb.quicksum(self.y[v, p] " + _VP + ")"
FORBIDDEN: tuple[Forbidden, ...] = (
    Forbidden(
        "self.model.addVar, addVars, addConstr, addConstrs, optimize, Params, setParam",
        "no new variables, constraints or solver settings: the variables are self.y, and the "
        "only constraint (each passenger to exactly one taxi) is fixed. setObjective is the "
        "only model call",
        (
            "x = self.model.addVar(vtype=GRB.BINARY)\nobj = x",
            "xs = self.model.addVars(3)\nobj = 0",
            "self.model.addConstr(" + _SUM + " >= 1)\nobj = 0",
            "self.model.addConstrs(self.y[v, p] <= 1 " + _VP + ")\nobj = 0",
            "self.model.optimize()\nobj = 0",
            "self.model.Params.MIPGap = 0.05\nobj = 0",
            "self.model.setParam('TimeLimit', 10)\nobj = 0",
        ),
    ),
    Forbidden(
        "GRB.BINARY, GRB.CONTINUOUS, gb.Model, gb.Var",
        "no new models or variables",
        ("t = GRB.BINARY\nobj = 0", "t = gb.GRB.CONTINUOUS\nobj = 0", "m = gb.Model()\nobj = 0"),
        kind="unknown_name",
    ),
    Forbidden(
        "import",
        "importing any other module (numpy, random, ...): gb, gp, GRB and math exist without "
        "an import, and nothing else does",
        ("import numpy as np\nobj = 0", "from random import random\nobj = 0"),
    ),
    Forbidden(
        "while",
        "`while` loops: loop with for over self.taxi, self.passenger or range(...)",
        ("obj = 0\nwhile obj < 3:\n    obj += 1",),
    ),
    Forbidden(
        "lambda",
        "`lambda`, and so sorted(..., key=...) or max(..., key=...); compute the values in "
        "a comprehension instead",
        (
            "f = lambda x: x\nobj = 0",
            "obj = sorted([1, 2], key=abs)[0]",
            "obj = max([1, 2], key=abs)",
        ),
    ),
    Forbidden(
        "def, class",
        "helper functions and classes: write everything inside dynamic_obj_func",
        ("def helper(x):\n    return x\nobj = 0", "class A:\n    pass\nobj = 0"),
    ),
    Forbidden(
        "try, with, raise, global, del, assert, yield, :=",
        "none of these statements has a place in an objective",
        (
            "try:\n    obj = 0\nexcept Exception:\n    obj = 1",
            "obj = 0\nassert obj == 0",
            "obj = (n := 1)",
        ),
    ),
    Forbidden(
        "writes to self",
        "self.* is read-only (self.M = ..., self.y[v, p] = ...): use local variables",
        ("self.M = 10\nobj = 0", "self.y[0, 0] = 1\nobj = 0"),
    ),
    Forbidden(
        "eval, exec, open, getattr, __import__, names starting with _",
        "introspection and input/output",
        ("obj = __import__('os')", "obj = getattr(self, 'M')", "obj = self.y.__class__"),
    ),
    Forbidden(
        "if/else, comparisons, max(), min(), abs() on variables",
        "Python if/else, comparisons and max()/min()/abs() of an expression with variables: "
        "their value is unknown until the solver runs. Use gb.max_/gb.min_/gb.abs_, or "
        "y[v, p] * parameter",
        (
            "obj = 0\nfor v in self.taxi:\n    for p in self.passenger:\n"
            "        if self.y[v, p] > 0:\n            obj += 1",
            "obj = max(" + _SUM + ", 1)",
        ),
        kind="nonlinear",
    ),
    Forbidden(
        f"powers above {MAX_POWER}",
        f"of an expression with variables: the objective is at most quadratic (expr ** "
        f"{MAX_POWER} or expr * expr is the highest power)",
        ("obj = gb.quicksum(self.y.sum(v, '*') ** 3 for v in self.taxi)",),
        kind="nonlinear",
    ),
    Forbidden(
        "division by variables",
        "dividing by an expression with variables; divide by parameters only",
        ("obj = 1 / (1 + " + _SUM + ")",),
        kind="nonlinear",
    ),
    Forbidden(
        "self.y[self.taxi[v].index, p]",
        "indexing self.y (or self.taxi, self.passenger) by .index: the keys are ids (v, p, "
        ".id); .index is only a position in the batch",
        ("obj = gb.quicksum(self.y[self.taxi[v].index, self.passenger[p].index] " + _VP + ")",),
        kind="type",
    ),
)

#: Statements and expressions refused outright, with the words of the checker's message.
FORBIDDEN_STMTS: dict[type, str] = {
    ast.While: "`while` loops (use `for` over self.taxi / self.passenger / range)",
    ast.Try: "`try` blocks",
    ast.With: "`with` blocks",
    ast.AsyncWith: "`async with`",
    ast.AsyncFor: "`async for`",
    ast.AsyncFunctionDef: "async functions",
    ast.FunctionDef: "nested function definitions (write everything inside the one function)",
    ast.ClassDef: "class definitions",
    ast.Raise: "`raise`",
    ast.Global: "`global`",
    ast.Nonlocal: "`nonlocal`",
    ast.Delete: "`del`",
    ast.Assert: "`assert`",
    ast.Match: "`match`",
}
FORBIDDEN_EXPRS: dict[type, str] = {
    ast.Lambda: "`lambda`",
    ast.Yield: "`yield`",
    ast.YieldFrom: "`yield from`",
    ast.Await: "`await`",
    ast.NamedExpr: "the walrus operator `:=`",
    ast.Starred: "starred arguments or targets (`*x`)",
}
#: Names refused as forbidden (not merely unknown).
_DANGEROUS_WORDS = (
    "exec eval open getattr setattr delattr hasattr globals locals vars __import__ compile "
    "type input breakpoint help dir id hash object super memoryview bytearray bytes "
    "classmethod staticmethod property iter next format repr str chr ord exit quit os sys "
    "subprocess importlib builtins __builtins__ callable isinstance issubclass"
)
DANGEROUS = frozenset(_DANGEROUS_WORDS.split())
#: Modules whose import lines are dropped with a note (their names are provided anyway).
GUROBI_MODULES: tuple[str, ...] = ("gurobipy",)
DROPPABLE_MODULES: tuple[str, ...] = ("gurobipy", "math")


def allowed_names() -> tuple[str, ...]:
    """Every free name an objective may use (besides its own local variables)."""
    return (*MODULE_NAMES, *BUILTINS)


def shown(entries: tuple[Allowed, ...]) -> tuple[Allowed, ...]:
    """The entries the prompt lists."""
    return tuple(e for e in entries if e.shown)


#: Every allowed entry, by section (for the prompt and the tests).
SECTIONS: dict[str, tuple[Allowed, ...]] = {
    "modules": MODULES,
    "self": SELF_MEMBERS,
    "taxi": TAXI_MEMBERS,
    "passenger": PASSENGER_MEMBERS,
    "model": MODEL_MEMBERS,
    "gurobi": GUROBI_MEMBERS,
    "GRB": GRB_MEMBERS,
    "math": MATH_MEMBERS,
    "builtins": BUILTIN_MEMBERS,
    "methods": METHOD_MEMBERS,
    "constructs": CONSTRUCTS,
}
