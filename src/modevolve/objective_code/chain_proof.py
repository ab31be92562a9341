"""A static proof that objective code may be compiled on a subset of the fleet (issue 23).

Level 1 keeps only the taxis an optimum can use (`dispatch.fleet_pruning`). For a manual
objective that is known before anything is computed; for objective code it used to be checked
on the whole fleet's compiled costs, so every step paid for compiling the program over all
taxis. `chain_proof(program)` reads the checked syntax tree (nothing runs) and proves, or
refuses to prove, three facts that let the program be compiled on the kept taxis alone:

* **Row-local.** Every cost term is `y[v, p] * coef` summed over `self.taxi` x
  `self.passenger`, or the load square `sum_v (sum_p y[v, p])^2`, combined with numeric
  weights; `coef` reads a taxi only through `self.taxi[v].start_pos` and `.arrival_time`
  (never its id, `len(self.taxi)` or another taxi). The step's cost of a taxi is then the same
  whichever other taxis are in the step, so compiling on a subset gives that subset's rows.
* **Sorted along the chains.** Along a chain (the taxis of one start zone ordered by
  available time) `start_pos` is fixed and `arrival_time` grows; each `coef` is shown
  non-decreasing in it by monotonicity rules (sums, products with a constant of known sign,
  max/min, odd or non-negative powers, comparisons as 0/1, `a if cond else b` with literal
  branches), and the weighted sum too.
* **Finite.** Each coefficient is bounded by `10**c * B**k` with `B` the step's largest
  number (`holds_on`), so a dropped taxi cannot overflow to inf where a kept one does not.

It also shows, or declines to show, a fourth fact that lets level 1 skip the matrix altogether
(`dispatch.assignment.code_zone_rows`, `dispatch.zone_flow`):

* **Zone-separable.** On a step where every taxi is available no earlier than every request
  (strictly later if `zone_strict`), each cost is g(start zone, passenger) + `zone_slope` x
  arrival_time with a literal slope, and every value is a multiple of 2**-EXACT_BITS below
  2**42, so float64 sums and products are exact (`Num.slope`, `Num.form`, `Num.exact`;
  `zone_tables_on` checks the step). max/min, comparisons and `a if c else b` are decided on
  the form alpha * arrival + rho * arrTime + R (R free of both, of known sign), which is >= 0
  where arrival >= arrTime >= 0 when alpha >= 0, alpha + rho >= 0 and R >= 0.

Travel times are taken as non-negative (every city's loader refuses a negative one);
`holds_on` checks it on the step.

Anything the rules do not cover is simply not proven (None): the step is then compiled over the
whole fleet and checked there, as before. Rules err on the side of refusing.
"""

from __future__ import annotations

import ast
import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from typing import Any

from modevolve.objective_code.context import DEFAULT_M
from modevolve.objective_code.pair_terms import NO_LINEAR, Term, term
from modevolve.objective_code.program import ObjectiveProgram

#: Largest literal accepted (a larger one, or an inf, is not proven).
MAX_LITERAL = 1e15
#: log10 of the largest coefficient bound `holds_on` accepts (float64 overflows near 308).
MAX_LOG10 = 300.0
#: Integer powers accepted (higher ones are not proven).
PROVEN_POWER = 3
#: `Num.form`'s sign of a rest that is exactly 0.
ZERO = 2
#: Literals that are multiples of 2**-EXACT_BITS keep zone tables exact (`Num.exact`).
EXACT_BITS = 10
#: log10 of the largest magnitude the zone tables accept: below 2**42, a multiple of 2**-10
#: is exact in float64.
EXACT_LOG10 = 42 * math.log10(2)


class Unproven(Exception):
    """The program is outside the rules (the message says where)."""


@dataclass(frozen=True)
class ChainProof:
    """What `chain_proof` established: the weight of the load square (0 without one) and the
    coefficients' bound |coef| <= 10**log10_scale * B**data_power."""

    load_weight: float
    data_power: int
    log10_scale: float
    #: Zone-separable with this slope in arrival_time (None: not shown): every cost is
    #: g(start zone, passenger) + zone_slope * arrival_time, every value exact, on a step where
    #: each taxi is available no earlier than each request (strictly later if `zone_strict`).
    zone_slope: float | None = None
    zone_strict: bool = False
    #: The linear part's coefficient as a term over the pair's fields (`pair_terms`; None:
    #: not recorded) and the objective's constant; not part of what was proven.
    linear: Term | None = field(default=None, compare=False)
    constant: float = field(default=0.0, compare=False)

    def holds_on(self, bound: float, least_travel_time: float) -> bool:
        """The proof applies to a step whose numbers are at most `bound` in magnitude (no
        coefficient can overflow) and whose travel times are non-negative (the rules take
        `self.distMatrix` entries as >= 0, as every city's loader checks)."""
        b = max(1.0, float(bound))
        finite = self.log10_scale + self.data_power * math.log10(b) <= MAX_LOG10
        return finite and least_travel_time >= 0

    def zone_tables_on(self, bound: float, least_available: int, requests: tuple[int, int]) -> bool:
        """The zone-separable form applies to a step: `holds_on`'s conditions, every value
        below 2**42 (exact), requests (least, latest) >= 0 and no later than the least
        available time (strictly before it if `zone_strict`)."""
        if self.zone_slope is None:
            return False
        b = max(1.0, float(bound))
        if self.log10_scale + self.data_power * math.log10(b) > EXACT_LOG10:
            return False
        first, latest = requests
        later = least_available > latest if self.zone_strict else least_available >= latest
        return first >= 0 and later


@dataclass(frozen=True)
class Num:
    """A per-pair number: `mono` along a chain (+1 non-decreasing, -1 non-increasing, 0
    constant), `sign` (+1 >= 0, -1 <= 0, 0 unknown), the literal `value` if known, `zone` for
    a raw zone field, and its bound 10**c * B**k."""

    mono: int
    sign: int
    value: float | None = None
    zone: bool = False
    k: int = 0
    c: float = 0.0
    #: zone-separable: the value is g(zone, passenger) + slope * arrival_time on a step where
    #: every taxi is available no earlier than every request (None: not shown)
    slope: float | None = None
    #: (alpha, rho, sign): the value is alpha * arrival_time + rho * arrTime + R with R free of
    #: both and of sign `sign` (+1 >= 0, -1 <= 0, ZERO = 0, 0 unknown); None: not of that form
    form: tuple[float, float, int] | None = None
    #: every value is a multiple of 2**-EXACT_BITS, so sums and products stay exact
    exact: bool = False
    #: a comparison's answer on every step where arr >= req (None: not known)
    given: float | None = None
    #: the value as an expression tree over the pair's fields (`pair_terms`; None: unknown)
    term: Term | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Key:
    """A loop variable over `self.taxi` or `self.passenger` (identity = one binding)."""

    record: str
    serial: int


@dataclass(frozen=True)
class Record:
    """`self.taxi[v]` or `self.passenger[p]` for the loop variable `key`."""

    key: Key


@dataclass(frozen=True)
class YTerm:
    """`coef * y[taxi, passenger]`, summed over the loop variables in `over`."""

    coef: Num
    taxi: Key
    passenger: Key
    over: frozenset[Key] = frozenset()


@dataclass(frozen=True)
class LoadSquare:
    """`(sum_p y[taxi, p]) ** 2` for one taxi loop variable."""

    taxi: Key


@dataclass(frozen=True)
class Obj:
    """A whole objective expression: the chain direction of its linear part (None: no linear
    part), its load-square weight, its coefficient bound."""

    mono: int | None
    load: float
    k: int = 0
    c: float = 0.0
    slope: float | None = 0.0  # of its linear part (`Num.slope`), exact values only
    exact: bool = True
    #: its linear part's coefficient as a term (`pair_terms.NO_LINEAR`: none; None: unknown),
    #: and its constant
    linear: Term | None = NO_LINEAR
    constant: float = 0.0


@dataclass(frozen=True)
class Lst:
    items: tuple[Any, ...]


@dataclass(frozen=True)
class Keys:
    """All keys of `self.taxi` or `self.passenger` (`taxis = list(self.taxi.keys())`)."""

    record: str


def chain_proof(program: ObjectiveProgram) -> ChainProof | None:
    """The proof for `program` (see the module docstring), or None where the rules stop."""
    try:
        return _Prover(program).prove()
    except Unproven:
        return None


def why_unproven(program: ObjectiveProgram) -> str:
    """Where the rules stopped ("" when proven): for tests and diagnostics."""
    try:
        _Prover(program).prove()
    except Unproven as e:
        return str(e)
    return ""


_serials = itertools.count()


def _lit(value: float) -> Num:
    if not math.isfinite(value) or abs(value) > MAX_LITERAL:
        raise Unproven(f"the literal {value!r} is outside +-{MAX_LITERAL:g}")
    sign = 1 if value > 0 else -1 if value < 0 else 1
    return Num(
        0, sign if value else 1, float(value), c=math.log10(max(abs(value), 1.0)),
        slope=0.0, form=(0.0, 0.0, sign if value else ZERO), exact=_dyadic(value),
        term=("lit", float(value)),
    )  # fmt: skip


def _dyadic(value: float) -> bool:
    scaled = value * 2**EXACT_BITS
    return math.isfinite(scaled) and scaled == round(scaled)


def _nonneg(form: tuple[float, float, int] | None) -> bool:
    """alpha * arr + rho * req + R >= 0 on a step with arr >= req >= 0: alpha (arr - req) +
    (alpha + rho) req + R with every part >= 0."""
    return form is not None and form[0] >= 0 and form[0] + form[1] >= 0 and form[2] in (1, ZERO)


def _negate(form: tuple[float, float, int] | None) -> tuple[float, float, int] | None:
    return None if form is None else (-form[0], -form[1], form[2] if form[2] == ZERO else -form[2])


def _form_sum(
    a: tuple[float, float, int] | None, b: tuple[float, float, int] | None
) -> tuple[float, float, int] | None:
    if a is None or b is None:
        return None
    sign = b[2] if a[2] == ZERO else a[2] if b[2] == ZERO or a[2] == b[2] else 0
    return (a[0] + b[0], a[1] + b[1], sign)


def _scaled(a: Num, w: float) -> dict[str, Any]:
    """The separable fields of w * a (w a literal)."""
    form = None
    if a.form is not None:
        s = 1 if w > 0 else -1 if w < 0 else 0
        rest = ZERO if a.form[2] == ZERO or not s else a.form[2] * s
        form = (a.form[0] * w, a.form[1] * w, rest)
    slope = None if a.slope is None else a.slope * w
    return {"slope": slope, "form": form, "exact": a.exact and _dyadic(w)}


def _flip(n: Num) -> Num:
    value = None if n.value is None else -n.value
    slope = None if n.slope is None else -n.slope
    return Num(-n.mono, -n.sign, value, k=n.k, c=n.c, slope=slope, form=_negate(n.form),
               exact=n.exact, term=term("neg", n.term))  # fmt: skip


def _join(a: int, b: int) -> int:
    """The direction of a sum of two terms (or of either branch)."""
    if a == 0 or a == b:
        return b
    if b == 0:
        return a
    raise Unproven("a term that grows with the taxi's available time meets one that shrinks")


def _scaled_term(t: Term | None, w: float) -> Term | None:
    """w times a linear part (as the compiler scales a form's coefficients)."""
    return NO_LINEAR if t == NO_LINEAR else term("mul", ("lit", float(w)), t)


def _sum_term(a: Term | None, b: Term | None) -> Term | None:
    """The linear part of a sum of two cost terms (one without a linear part adds nothing)."""
    if a == NO_LINEAR:
        return b
    return a if b == NO_LINEAR else term("add", a, b)


def _plus(obj: Obj, value: float | None) -> Obj:
    """A cost term plus a literal: only its constant changes."""
    return dataclasses.replace(obj, constant=obj.constant + float(value or 0.0))


def _add(a: Num, b: Num) -> Num:
    if a.value is not None and b.value is not None:
        return _lit(a.value + b.value)
    sign = a.sign if a.sign == b.sign else 0
    slope = None if a.slope is None or b.slope is None else a.slope + b.slope
    return Num(_join(a.mono, b.mono), sign, k=max(a.k, b.k), c=max(a.c, b.c) + math.log10(2),
               slope=slope, form=_form_sum(a.form, b.form), exact=a.exact and b.exact,
               term=term("add", a.term, b.term))  # fmt: skip


def _mul(a: Num, b: Num) -> Num:
    if a.value is not None and b.value is not None:
        return _lit(a.value * b.value)
    if a.mono == 0 and b.mono == 0:
        mono = 0
    elif a.mono == 0 or b.mono == 0:
        const, other = (a, b) if a.mono == 0 else (b, a)
        if const.sign == 0:
            raise Unproven("a varying term is multiplied by a constant of unknown sign")
        mono = other.mono * const.sign if const.value != 0 else 0
    elif a.sign == b.sign == 1 and a.mono == b.mono:
        mono = a.mono  # a product of non-negative factors moving the same way
    else:
        raise Unproven("a product of two terms that vary with the available time")
    sep: dict[str, Any] = {"exact": a.exact and b.exact}
    if a.value is not None or b.value is not None:
        lit, other = (a, b) if a.value is not None else (b, a)
        assert lit.value is not None
        sep = _scaled(other, lit.value)
    elif a.slope == 0 and b.slope == 0:
        sep["slope"] = 0.0
    return Num(mono, a.sign * b.sign, k=a.k + b.k, c=a.c + b.c, term=term("mul", a.term, b.term),
               **sep)  # fmt: skip


def _power(a: Num, n: float | None) -> Num:
    if a.value is not None and n is not None:
        try:
            value = a.value**n
        except (OverflowError, ZeroDivisionError):
            raise Unproven("a power of literals that overflows") from None
        if isinstance(value, complex):
            raise Unproven("a complex power of literals")
        return _lit(float(value))
    if n is None or n != int(n) or not 0 <= n <= PROVEN_POWER:
        raise Unproven(f"a power other than 0..{PROVEN_POWER}")
    e = int(n)
    if e == 0:
        return _lit(1.0)
    if a.mono == 0 or e == 1 or e % 2 == 1:
        mono, sign = a.mono, a.sign
    elif a.sign != 0:
        mono, sign = a.mono * a.sign, 1  # x^2 grows with x >= 0, shrinks with x <= 0
    else:
        raise Unproven("an even power of a term of unknown sign")
    if e % 2 == 0:
        sign = 1
    if e == 1:
        return a
    return Num(mono, sign, k=a.k * e, c=a.c * e, slope=0.0 if a.slope == 0 else None,
               exact=a.exact, term=term("pow", a.term, float(e)))  # fmt: skip


def _extreme(args: list[Num], largest: bool) -> Num:
    values = [a.value for a in args if a.value is not None]
    if len(values) == len(args):
        return _lit(max(values) if largest else min(values))
    mono = 0
    for a in args:
        mono = _join(mono, a.mono)
    pos = [a.sign == 1 or (a.value is not None and a.value >= 0) for a in args]
    neg = [a.sign == -1 or (a.value is not None and a.value <= 0) for a in args]
    if largest:
        sign = 1 if any(pos) else -1 if all(neg) else 0
    else:
        sign = -1 if any(neg) else 1 if all(pos) else 0
    bound: dict[str, Any] = {"k": max(a.k for a in args), "c": max(a.c for a in args)}
    bound["term"] = term("max" if largest else "min", tuple(a.term for a in args))
    if all(a.slope == 0 for a in args):
        return Num(mono, sign, slope=0.0, exact=all(a.exact for a in args), **bound)
    for a in args:  # one argument that is the extreme on every step where arr >= req
        gaps = [_form_sum(a.form, _negate(b.form)) for b in args if b is not a]
        if all(_nonneg(g if largest else _negate(g)) for g in gaps):
            return Num(mono, sign, slope=a.slope, form=a.form, exact=a.exact, **bound)
    return Num(mono, sign, **bound)


def _compare(op: ast.cmpop, a: Num, b: Num, strict: list[bool]) -> Num:
    """`a op b` as 0/1: [a - b > 0] grows with a - b, [a - b < 0] shrinks. Zone-separable when
    neither side reads the available time, or when the answer is the same on every step where
    arr >= req (arr > req where that needs it: `strict[0]` is then set)."""
    d = _join(a.mono, -b.mono)
    if isinstance(op, ast.Gt | ast.GtE):
        mono = d
    elif isinstance(op, ast.Lt | ast.LtE):
        mono = -d
    elif d == 0:
        mono = 0
    else:
        raise Unproven("== or != on a term that varies with the available time")
    value = term("cmp", type(op).__name__, a.term, b.term)
    if a.slope == 0 and b.slope == 0:
        return Num(mono, 1, slope=0.0, exact=True, term=value)
    gap = _form_sum(a.form, _negate(b.form))
    if isinstance(op, ast.Lt | ast.LtE):
        gap = _negate(gap)  # a < b is b > a
    positive = _nonneg(gap) and gap is not None and gap[0] > 0  # > 0 where arr > req
    answer: float | None = None
    if isinstance(op, ast.Gt | ast.Lt):
        if _nonneg(_negate(gap)):
            answer = 0.0
        elif positive:
            answer, strict[0] = 1.0, True
    elif isinstance(op, ast.GtE | ast.LtE):
        if _nonneg(gap):
            answer = 1.0
        elif _nonneg(_negate(gap)) and _negate(gap)[0] > 0:  # type: ignore[index]
            answer, strict[0] = 0.0, True
    if answer is None:
        return Num(mono, 1, term=value)
    return Num(mono, 1, slope=0.0, form=(0.0, 0.0, 1), exact=True, given=answer, term=value)


class _Prover:
    """One pass over the function body (straight-line statements only)."""

    def __init__(self, program: ObjectiveProgram) -> None:
        checked = program.compiled.checked
        if checked.params:
            raise Unproven("not an objective function")
        self.fn = checked.function
        self.globals = checked.globals
        self.assigned = checked.assigned
        self.env: dict[str, Any] = {}
        self.final: Obj | None = None
        #: The largest bound of any per-pair value met (a comparison's 0/1 result has bound 1
        #: but its operands must not overflow either).
        self.seen = (0, 0.0)
        #: set when the zone tables need every taxi available strictly after every request
        self.strict = [False]

    def prove(self) -> ChainProof:
        body = self.fn.body
        for i, stmt in enumerate(body):
            self.statement(stmt, last=i == len(body) - 1)
        obj = self.final
        if obj is None:
            raise Unproven("no final setObjective call")
        if obj.mono == -1:
            raise Unproven("the costs shrink with the available time")
        slope = obj.slope if obj.exact and obj.slope is not None else None
        return ChainProof(
            obj.load, max(obj.k, self.seen[0]), max(obj.c, self.seen[1]), slope, self.strict[0],
            obj.linear, obj.constant,
        )  # fmt: skip

    # -- statements -------------------------------------------------------------------------
    def statement(self, stmt: ast.stmt, last: bool) -> None:
        if self.final is not None:
            raise Unproven("a statement after setObjective")
        if isinstance(stmt, ast.Pass):
            return
        if isinstance(stmt, ast.Expr):
            if isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str):
                return
            if last and isinstance(stmt.value, ast.Call) and self.is_set_objective(stmt.value):
                self.final = self.objective(stmt.value)
                return
            raise Unproven(f"line {stmt.lineno}: an expression statement")
        if isinstance(stmt, ast.Assign):
            if len(stmt.targets) != 1 or not isinstance(stmt.targets[0], ast.Name):
                raise Unproven(f"line {stmt.lineno}: an assignment to something but a name")
            self.env[stmt.targets[0].id] = self.top(stmt.value)
            return
        if isinstance(stmt, ast.AugAssign) and isinstance(stmt.target, ast.Name):
            name = stmt.target.id
            if name not in self.env:
                raise Unproven(f"line {stmt.lineno}: {name} is updated before it is set")
            self.env[name] = self.top_binop(stmt.op, self.env[name], self.top(stmt.value))
            return
        raise Unproven(f"line {stmt.lineno}: a {type(stmt).__name__} statement")

    def is_set_objective(self, node: ast.Call) -> bool:
        f = node.func
        return (
            isinstance(f, ast.Attribute)
            and f.attr == "setObjective"
            and isinstance(f.value, ast.Attribute)
            and f.value.attr == "model"
            and self.is_self(f.value.value)
        )

    def objective(self, call: ast.Call) -> Obj:
        if call.keywords or len(call.args) != 2 or not self.is_minimize(call.args[1]):
            raise Unproven("setObjective without gb.GRB.MINIMIZE as its second argument")
        value = self.top(call.args[0])
        if isinstance(value, Num) and value.value is not None:
            return Obj(None, 0.0, constant=value.value)
        if not isinstance(value, Obj):
            raise Unproven("the objective is not a weighted sum of cost terms")
        return value

    def is_minimize(self, node: ast.expr) -> bool:
        if not (isinstance(node, ast.Attribute) and node.attr == "MINIMIZE"):
            return False
        base = node.value
        if isinstance(base, ast.Name):
            return self.meaning(base.id) == "GRB"
        return (
            isinstance(base, ast.Attribute)
            and base.attr == "GRB"
            and isinstance(base.value, ast.Name)
            and self.meaning(base.value.id) == "gurobi"
        )

    # -- names ------------------------------------------------------------------------------
    def meaning(self, name: str) -> str:
        """What a free name denotes ("" for a local or an unknown name)."""
        return "" if name in self.env or name in self.assigned else self.globals.get(name, "")

    def is_self(self, node: ast.expr) -> bool:
        return isinstance(node, ast.Name) and self.meaning(node.id) == "self"

    def function(self, node: ast.expr) -> str:
        """`builtin.max`, `gurobi.quicksum`, ... for a called name, else ""."""
        if isinstance(node, ast.Name):
            return self.meaning(node.id)
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and self.meaning(node.value.id) == "gurobi"
        ):
            return f"gurobi.{node.attr}"
        return ""

    def self_member(self, node: ast.expr) -> str:
        if isinstance(node, ast.Attribute) and self.is_self(node.value):
            return node.attr
        return ""

    # -- top-level values -------------------------------------------------------------------
    def top(self, node: ast.expr) -> Any:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return _lit(float(node.value))  # type: ignore[arg-type]
        if isinstance(node, ast.Name):
            if node.id not in self.env:
                raise Unproven(f"the name {node.id} at the top level")
            return self.env[node.id]
        if isinstance(node, ast.List | ast.Tuple):
            return Lst(tuple(self.top(e) for e in node.elts))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = self.top(node.operand)
            return v if isinstance(node.op, ast.UAdd) else self.scale(v, -1.0)
        if isinstance(node, ast.BinOp):
            return self.top_binop(node.op, self.top(node.left), self.top(node.right))
        if self.self_member(node) == "M":
            return _lit(float(DEFAULT_M))
        if isinstance(node, ast.Call):
            keys = self.all_keys(node)
            return keys if keys is not None else self.top_call(node)
        raise Unproven(f"line {getattr(node, 'lineno', '?')}: {type(node).__name__}")

    def all_keys(self, node: ast.expr) -> Keys | None:
        """`self.taxi.keys()`, `list(self.taxi)` or `list(self.taxi.keys())` (and passengers)."""
        if (
            isinstance(node, ast.Call)
            and self.function(node.func) == "builtin.list"
            and len(node.args) == 1
            and not node.keywords
        ):
            node = node.args[0]
        base = node
        if isinstance(node, ast.Call):
            f = node.func
            if node.args or node.keywords or not isinstance(f, ast.Attribute) or f.attr != "keys":
                return None
            base = f.value
        record = self.self_member(base)
        return Keys(record) if record in ("taxi", "passenger") else None

    def scale(self, v: Any, w: float) -> Any:
        if isinstance(v, Num) and v.value is not None:
            return _lit(v.value * w)
        if isinstance(v, Obj):
            mono = None if v.mono is None else (v.mono * (1 if w > 0 else -1) if w else 0)
            slope = None if v.slope is None else v.slope * w
            return Obj(mono, v.load * w, v.k, v.c + math.log10(max(abs(w), 1.0)), slope,
                       v.exact and _dyadic(w), _scaled_term(v.linear, w),
                       v.constant * w)  # fmt: skip
        raise Unproven("a weight times something but a number or a cost term")

    def top_binop(self, op: ast.operator, a: Any, b: Any) -> Any:
        lit_a = isinstance(a, Num) and a.value is not None
        lit_b = isinstance(b, Num) and b.value is not None
        if lit_a and lit_b:
            return self.pair_binop(op, a, b)
        if isinstance(op, ast.Mult):
            if lit_a:
                return self.scale(b, a.value)
            if lit_b:
                return self.scale(a, b.value)
        if isinstance(op, ast.Div) and lit_b and b.value:
            return self.scale(a, 1.0 / b.value)
        if isinstance(op, ast.Add | ast.Sub):
            if isinstance(op, ast.Sub):
                b = self.scale(b, -1.0)
            if lit_a:
                return _plus(b, a.value) if isinstance(b, Obj) else self.fail_sum()
            if lit_b:
                return _plus(a, b.value) if isinstance(a, Obj) else self.fail_sum()
            if isinstance(a, Obj) and isinstance(b, Obj):
                mono = b.mono if a.mono is None else a.mono if b.mono is None else None
                if mono is None and a.mono is not None and b.mono is not None:
                    mono = _join(a.mono, b.mono)
                slope = None if a.slope is None or b.slope is None else a.slope + b.slope
                return Obj(mono, a.load + b.load, max(a.k, b.k), max(a.c, b.c) + math.log10(2),
                           slope, a.exact and b.exact, _sum_term(a.linear, b.linear),
                           a.constant + b.constant)  # fmt: skip
        raise Unproven("an operation on cost terms other than a weighted sum")

    def fail_sum(self) -> Any:
        raise Unproven("a sum of a number and something but a cost term")

    def top_call(self, node: ast.Call) -> Any:
        f = self.function(node.func)
        if f not in ("builtin.sum", "gurobi.quicksum") or node.keywords or len(node.args) != 1:
            raise Unproven(f"line {node.lineno}: a call of {f or 'something'} at the top level")
        arg = node.args[0]
        if isinstance(arg, ast.GeneratorExp | ast.ListComp):
            gen = arg.generators
            if len(gen) == 1 and self.is_zip(gen[0].iter):
                return self.zip_sum(arg)
            value = self.summation(arg, {})
            if not isinstance(value, Obj):
                raise Unproven(f"line {node.lineno}: a sum that is not over taxis and passengers")
            return value
        items = self.top(arg)
        if not isinstance(items, Lst) or not items.items:
            raise Unproven(f"line {node.lineno}: a sum of something but a list")
        total = items.items[0]
        for item in items.items[1:]:
            total = self.top_binop(ast.Add(), total, item)
        return total

    def is_zip(self, node: ast.expr) -> bool:
        return isinstance(node, ast.Call) and self.function(node.func) == "builtin.zip"

    def zip_sum(self, gen: ast.GeneratorExp | ast.ListComp) -> Any:
        """`sum(w * c for w, c in zip(weights, costs))` over literal lists."""
        comp = gen.generators[0]
        assert isinstance(comp.iter, ast.Call)
        target = comp.target
        if comp.ifs or comp.iter.keywords or not isinstance(target, ast.Tuple):
            raise Unproven("a zip loop with filters or keywords")
        names = [t.id if isinstance(t, ast.Name) else "" for t in target.elts]
        lists = [self.top(a) for a in comp.iter.args]
        if "" in names or len(names) != len(lists) or not all(isinstance(x, Lst) for x in lists):
            raise Unproven("a zip over something but named lists")
        saved = dict(self.env)
        total: Any = None
        for row in zip(*(x.items for x in lists), strict=False):
            self.env.update(dict(zip(names, row, strict=True)))
            value = self.top(gen.elt)
            total = value if total is None else self.top_binop(ast.Add(), total, value)
        self.env = saved
        if total is None:
            raise Unproven("an empty zip")
        return total

    # -- sums over taxis and passengers ---------------------------------------------------
    def summation(self, gen: ast.GeneratorExp | ast.ListComp, scope: dict[str, Any]) -> Any:
        """quicksum(elt for ... in self.taxi / self.passenger): a YTerm, a LoadSquare summed,
        or an Obj once every loop of the y term is summed."""
        inner = dict(scope)
        keys: list[Key] = []
        for comp in gen.generators:
            if comp.ifs or comp.is_async:
                raise Unproven(f"line {gen.lineno}: a filtered loop")
            keys.append(self.bind(comp.target, comp.iter, inner))
        value = self.inner(gen.elt, inner)
        if isinstance(value, YTerm):
            over = value.over | frozenset(keys)
            if len(over) != len(value.over) + len(keys) or not over <= {
                value.taxi,
                value.passenger,
            }:
                raise Unproven(f"line {gen.lineno}: a loop that is not the y term's taxi/passenger")
            if over == {value.taxi, value.passenger}:
                coef = value.coef
                return Obj(coef.mono, 0.0, coef.k, coef.c, coef.slope, coef.exact, coef.term)
            return YTerm(value.coef, value.taxi, value.passenger, over)
        if isinstance(value, LoadSquare) and keys == [value.taxi]:
            return Obj(None, 1.0)
        raise Unproven(f"line {gen.lineno}: a sum of something but y terms or a load square")

    def bind(self, target: ast.expr, it: ast.expr, scope: dict[str, Any]) -> Key:
        alias = self.env.get(it.id) if isinstance(it, ast.Name) and it.id not in scope else None
        if isinstance(alias, Keys) and isinstance(target, ast.Name):
            key = Key(alias.record, next(_serials))
            scope[target.id] = key
            return key
        base, method = it, ""
        if isinstance(it, ast.Call) and isinstance(it.func, ast.Attribute) and not it.args:
            base, method = it.func.value, it.func.attr
        record = {"taxi": "taxi", "passenger": "passenger"}.get(self.self_member(base), "")
        if not record or method not in ("", "keys", "items"):
            raise Unproven("a loop over something but self.taxi or self.passenger")
        key = Key(record, next(_serials))
        if method == "items":
            if not (isinstance(target, ast.Tuple) and len(target.elts) == 2):
                raise Unproven("an .items() loop without a (key, record) target")
            k, r = target.elts
            if not (isinstance(k, ast.Name) and isinstance(r, ast.Name)):
                raise Unproven("an .items() loop target that is not two names")
            scope[k.id], scope[r.id] = key, Record(key)
        elif isinstance(target, ast.Name):
            scope[target.id] = key
        else:
            raise Unproven("a loop target that is not a name")
        return key

    def inner(self, node: ast.expr, scope: dict[str, Any]) -> Any:
        """An expression holding y: y[v, p], coef * y, nested sums, a load squared."""
        if isinstance(node, ast.Subscript) and self.self_member(node.value) == "y":
            idx = node.slice
            if not (isinstance(idx, ast.Tuple) and len(idx.elts) == 2):
                raise Unproven("self.y not indexed by [v, p]")
            v, p = (scope.get(e.id) if isinstance(e, ast.Name) else None for e in idx.elts)
            if not (isinstance(v, Key) and v.record == "taxi"):
                raise Unproven("self.y's first index is not a taxi loop variable")
            if not (isinstance(p, Key) and p.record == "passenger"):
                raise Unproven("self.y's second index is not a passenger loop variable")
            return YTerm(_lit(1.0), v, p)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
            for y_side, other in ((node.left, node.right), (node.right, node.left)):
                if self.holds_y(y_side) and not self.holds_y(other):
                    term = self.inner(y_side, scope)
                    if not isinstance(term, YTerm) or term.over:
                        raise Unproven("a factor times something but an unsummed y term")
                    return YTerm(
                        _mul(term.coef, self.pair(other, scope)), term.taxi, term.passenger
                    )
            raise Unproven("a product of two y terms")
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            base = self.inner(node.left, scope)
            exponent = self.pair(node.right, scope)
            unit = isinstance(base, YTerm) and base.coef.value == 1.0
            if unit and exponent.value == 2.0 and base.over == {base.passenger}:
                return LoadSquare(base.taxi)
            raise Unproven("a power of y terms other than a taxi's load squared")
        if isinstance(node, ast.Call) and self.function(node.func) in (
            "builtin.sum",
            "gurobi.quicksum",
        ):
            if node.keywords or len(node.args) != 1:
                raise Unproven("a sum with keywords")
            arg = node.args[0]
            if not isinstance(arg, ast.GeneratorExp | ast.ListComp):
                raise Unproven("a sum of something but a loop")
            value = self.summation(arg, scope)
            if isinstance(value, Obj):
                raise Unproven("a complete sum inside another sum")
            return value
        raise Unproven(f"line {getattr(node, 'lineno', '?')}: {type(node).__name__} with y")

    def holds_y(self, node: ast.expr) -> bool:
        return any(self.self_member(n) == "y" for n in ast.walk(node) if isinstance(n, ast.expr))

    # -- per-pair numbers -------------------------------------------------------------------
    def pair(self, node: ast.expr, scope: dict[str, Any]) -> Num:
        value = self.pair_value(node, scope)
        if not isinstance(value, Num):
            raise Unproven(f"line {getattr(node, 'lineno', '?')}: not a number")
        self.seen = (max(self.seen[0], value.k), max(self.seen[1], value.c))
        return value

    def pair_value(self, node: ast.expr, scope: dict[str, Any]) -> Any:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return _lit(float(node.value))  # type: ignore[arg-type]
        if isinstance(node, ast.Name):
            if node.id in scope:
                return scope[node.id]
            value = self.env.get(node.id)
            if isinstance(value, Num) and value.value is not None:
                return value
            raise Unproven(f"the name {node.id} in a cost")
        if self.self_member(node) == "M":
            return _lit(float(DEFAULT_M))
        if isinstance(node, ast.Attribute):
            return self.field(self.pair_value(node.value, scope), node.attr)
        if isinstance(node, ast.Subscript):
            return self.subscript(node, scope)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return _flip(self.pair(node.operand, scope))
            if isinstance(node.op, ast.UAdd):
                return self.pair(node.operand, scope)
            if isinstance(node.op, ast.Not) and isinstance(node.operand, ast.Compare):
                inner = self.pair(node.operand, scope)
                given = None if inner.given is None else 1.0 - inner.given
                return Num(-inner.mono, 1, slope=inner.slope, exact=inner.exact, given=given,
                           term=term("not", inner.term))  # fmt: skip
            raise Unproven("a unary operator other than -, + or not")
        if isinstance(node, ast.BinOp):
            return self.pair_binop(
                node.op, self.pair(node.left, scope), self.pair(node.right, scope)
            )
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1:
                raise Unproven("a chained comparison")
            a, b = self.pair(node.left, scope), self.pair(node.comparators[0], scope)
            return _compare(node.ops[0], a, b, self.strict)
        if isinstance(node, ast.IfExp):
            return self.if_exp(node, scope)
        if isinstance(node, ast.Call):
            f = self.function(node.func)
            if node.keywords or not node.args:
                raise Unproven(f"a call of {f or 'something'} in a cost")
            args = [self.pair(a, scope) for a in node.args]
            if f in ("builtin.max", "builtin.min") and len(args) >= 2:
                return _extreme(args, f == "builtin.max")
            if f == "builtin.abs" and len(args) == 1:
                a = args[0]
                if a.mono == 0 or a.sign != 0:
                    sep: dict[str, Any] = {}
                    if a.slope == 0:
                        sep = {"slope": 0.0, "exact": a.exact}
                    elif _nonneg(a.form):
                        sep = {"slope": a.slope, "form": a.form, "exact": a.exact}
                    elif _nonneg(_negate(a.form)):
                        sep = _scaled(a, -1.0)
                    return Num(a.mono * (a.sign or 1), 1, None if a.value is None else abs(a.value),
                               k=a.k, c=a.c, term=term("abs", a.term), **sep)  # fmt: skip
                raise Unproven("abs of a varying term of unknown sign")
            raise Unproven(f"a call of {f or 'something'} in a cost")
        raise Unproven(f"line {getattr(node, 'lineno', '?')}: {type(node).__name__} in a cost")

    def pair_binop(self, op: ast.operator, a: Num, b: Num) -> Num:
        if isinstance(op, ast.Add):
            return _add(a, b)
        if isinstance(op, ast.Sub):
            return _add(a, _flip(b))
        if isinstance(op, ast.Mult):
            return _mul(a, b)
        if isinstance(op, ast.Div):
            if b.value is None or b.value == 0:
                raise Unproven("a division by something but a non-zero literal")
            if a.value is not None:
                return _lit(a.value / b.value)
            s = 1 if b.value > 0 else -1
            sep = _scaled(a, 1.0 / b.value)
            sep["exact"] = sep["exact"] and math.frexp(b.value)[0] in (0.5, -0.5)  # 2**n only
            return Num(a.mono * s, a.sign * s, k=a.k, c=a.c - math.log10(min(abs(b.value), 1.0)),
                       term=term("div", a.term, float(b.value)), **sep)  # fmt: skip
        if isinstance(op, ast.Pow):
            return _power(a, b.value)
        raise Unproven(f"the operator {type(op).__name__}")

    def if_exp(self, node: ast.IfExp, scope: dict[str, Any]) -> Num:
        if not isinstance(node.test, ast.Compare | ast.UnaryOp):
            raise Unproven("a condition that is not a comparison")
        test = self.pair(node.test, scope)
        a, b = self.pair(node.body, scope), self.pair(node.orelse, scope)
        bound: dict[str, Any] = {"k": max(a.k, b.k), "c": max(a.c, b.c)}
        bound["term"] = term("if", test.term, a.term, b.term)
        sep: dict[str, Any] = {}
        known = test.given
        if known is not None:  # the same branch on every step where the zone tables apply
            pick = a if known else b
            sep = {"slope": pick.slope, "form": pick.form, "exact": pick.exact}
        elif test.slope == 0 and a.slope is not None and a.slope == b.slope:
            sep = {"slope": a.slope, "exact": a.exact and b.exact}
        if test.mono == 0:  # the same branch along a whole chain
            sign = a.sign if a.sign == b.sign else 0
            return Num(_join(a.mono, b.mono), sign, **bound, **sep)
        if a.value is None or b.value is None:
            raise Unproven("a varying condition choosing between non-literal values")
        step = 0 if a.value == b.value else (1 if a.value > b.value else -1)
        sign = 1 if min(a.value, b.value) >= 0 else -1 if max(a.value, b.value) <= 0 else 0
        return Num(test.mono * step, sign, **bound, **sep)

    def field(self, record: Any, name: str) -> Num:
        if not isinstance(record, Record):
            raise Unproven(f"the attribute .{name} of something but a taxi or passenger")
        if record.key.record == "taxi":
            if name == "start_pos":
                return Num(0, 0, zone=True, k=1, slope=0.0, exact=True, term=("taxi", name))
            if name == "arrival_time":
                return Num(1, 0, k=1, slope=1.0, form=(1.0, 0.0, ZERO), exact=True,
                           term=("taxi", name))  # fmt: skip
            raise Unproven(f"the taxi field .{name}")
        if name in ("origin", "destination"):
            return Num(0, 0, zone=True, k=1, slope=0.0, exact=True, term=("passenger", name))
        if name == "arrTime":
            return Num(0, 0, k=1, slope=0.0, form=(0.0, 1.0, ZERO), exact=True,
                       term=("passenger", name))  # fmt: skip
        raise Unproven(f"the passenger field .{name}")

    def subscript(self, node: ast.Subscript, scope: dict[str, Any]) -> Any:
        member = self.self_member(node.value)
        if member in ("taxi", "passenger"):
            key = self.pair_value(node.slice, scope)
            if not (isinstance(key, Key) and key.record == member):
                raise Unproven(f"self.{member}[...] not indexed by its loop variable")
            return Record(key)
        inner = node.value
        if isinstance(inner, ast.Subscript) and self.self_member(inner.value) == "distMatrix":
            a, b = self.pair(inner.slice, scope), self.pair(node.slice, scope)
            if not (a.zone and b.zone):
                raise Unproven("self.distMatrix indexed by something but zone fields")
            # >= 0: `holds_on` checks the step's travel times
            return Num(0, 1, k=1, slope=0.0, form=(0.0, 0.0, 1), exact=True,
                       term=term("dist", a.term, b.term))  # fmt: skip
        raise Unproven("a subscript other than self.taxi[v], self.passenger[p], distMatrix[a][b]")
