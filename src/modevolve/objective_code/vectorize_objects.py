"""Symbolic objects of the vectorising compiler: what `self`, tables, records, sequences, dicts
and loop accumulators are while a program is evaluated over arrays (see `vectorize.py`)."""

from __future__ import annotations

import ast
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from modevolve.objective_code.allowlist import GUROBI_ATTRS
from modevolve.objective_code.vectorize_step import Index
from modevolve.objective_code.vectorize_values import (
    Arr,
    Lin,
    NotVectorizable,
    Quad,
    Space,
    dims_of,
    free_dims,
    union,
)

#: Concrete iterables up to this length are unrolled; tables and longer ranges are dimensions.
MAX_UNROLL = 64
FORMS = (Lin, Quad)


class TableLen(int):
    """len(self.taxi) / len(self.passenger): a range over it becomes a dimension."""


NUMS = (int, float, bool, TableLen)

# ------------------------------------------------------------------------------------------------
# symbolic objects the program sees


@dataclass(frozen=True, slots=True)
class Table:
    """self.taxi / self.passenger."""

    kind: str  # "taxi" | "passenger"


@dataclass(frozen=True, slots=True)
class Rec:
    """self.taxi[v] / self.passenger[p]: a record at some position(s)."""

    kind: str
    pos: Any  # Arr of positions or an int


@dataclass(frozen=True, slots=True)
class Row:
    """self.distMatrix[o]: a row of travel times."""

    pos: Any  # zone position(s) of the origin


@dataclass(frozen=True, slots=True)
class Ns:
    """A namespace or singleton: self, gb, GRB, math, self.distMatrix, self.y, self.model."""

    name: str


@dataclass(frozen=True, slots=True)
class Fn:
    """A callable name: "builtin.sum", "gurobi.quicksum", "math.sqrt", ..."""

    name: str


@dataclass(frozen=True, slots=True)
class Method:
    """A method bound to one of these objects (or a local list or dict)."""

    name: str
    obj: Any


@dataclass(frozen=True, slots=True, eq=False)
class Seq:
    """A sequence whose elements are `elem` over the hidden dimension `dim` (length n)."""

    dim: int
    elem: Any
    n: int
    indexable: bool = True  # a list or range; dict views are not


@dataclass(frozen=True, slots=True, eq=False)
class Chunk:
    """Elements appended in loops over `dims` (one per point where `mask`)."""

    value: Any
    dims: tuple[int, ...]
    mask: Any


@dataclass(frozen=True, slots=True, eq=False)
class Acc:
    """A name accumulated in the loop over `dim`: base + the (masked) increments."""

    base: Any
    incs: tuple[Any, ...]
    dim: int


@dataclass(frozen=True, slots=True, eq=False)
class Poison:
    reason: str


@dataclass(eq=False)
class Block:
    keys: tuple[Arr, ...]
    index: tuple[Index, ...]
    value: Any
    mask: Any


class LocalDict:
    """A local dict: concrete items, or blocks written with loop-variable keys. A dict created
    inside loops (`owner`: their dimensions) is one dict per iteration: its values may depend on
    those dimensions."""

    def __init__(self, items: dict[Any, Any] | None = None, owner: tuple[int, ...] = ()) -> None:
        self.items: dict[Any, Any] = items or {}
        self.blocks: list[Block] = []
        self.owner = owner


SELF, DIST, YTAB, MODEL = Ns("self"), Ns("distMatrix"), Ns("y"), Ns("model")
GB, GRB, MATH = Ns("gurobi"), Ns("GRB"), Ns("math")
GB_FUNCS = tuple(a for a in GUROBI_ATTRS if a != "GRB")
NP_MATH: dict[str, Callable[..., Any]] = {
    "sqrt": np.sqrt, "exp": np.exp, "log2": np.log2, "log10": np.log10, "log1p": np.log1p,
    "ceil": np.ceil, "floor": np.floor, "trunc": np.trunc, "fabs": np.abs, "sin": np.sin,
    "cos": np.cos, "tan": np.tan, "atan": np.arctan, "tanh": np.tanh, "pow": np.power,
    "atan2": np.arctan2, "hypot": np.hypot, "copysign": np.copysign,
}  # fmt: skip
NP_CMP: dict[type, Callable[[Any, Any], Any]] = {
    ast.Eq: np.equal, ast.NotEq: np.not_equal, ast.Lt: np.less, ast.LtE: np.less_equal,
    ast.Gt: np.greater, ast.GtE: np.greater_equal,
}  # fmt: skip
PY_CMP: dict[type, Callable[[Any, Any], bool]] = {
    ast.Eq: lambda a, b: a == b, ast.NotEq: lambda a, b: a != b, ast.Lt: lambda a, b: a < b,
    ast.LtE: lambda a, b: a <= b, ast.Gt: lambda a, b: a > b, ast.GtE: lambda a, b: a >= b,
    ast.Is: lambda a, b: a is b, ast.IsNot: lambda a, b: a is not b,
    ast.In: lambda a, b: a in b, ast.NotIn: lambda a, b: a not in b,
}  # fmt: skip
ARITH = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "//",
          ast.Mod: "%", ast.Pow: "**"}  # fmt: skip
NP_OP = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.true_divide,
          "//": np.floor_divide, "%": np.mod, "**": np.power}  # fmt: skip
PY_OP: dict[str, Callable[[Any, Any], Any]] = {
    "+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
    "/": lambda a, b: a / b, "//": lambda a, b: a // b, "%": lambda a, b: a % b,
    "**": lambda a, b: a**b,
}  # fmt: skip


def refuse(reason: str, node: ast.AST | None = None) -> NotVectorizable:
    line = getattr(node, "lineno", None)
    return NotVectorizable(f"{reason} (line {line})" if line else reason)


def assigned_names(body: list[ast.stmt]) -> set[str]:
    names: set[str] = set()
    for stmt in body:
        for node in ast.walk(stmt):
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                names.add(node.id)
    return names


def dims_in(v: Any) -> tuple[int, ...]:
    """The free dimensions a value depends on."""
    t = type(v)
    if t is Arr:
        return cast(tuple[int, ...], v.dims)
    if t in FORMS:
        return free_dims(v)
    if t is Rec or t is Row:
        return dims_of(v.pos)
    if t is tuple:
        return union(*(dims_in(x) for x in v))
    if t is LocalDict:
        return cast(tuple[int, ...], v.owner)
    return ()


# ------------------------------------------------------------------------------------------------
# helpers


MISSING = object()


@dataclass(slots=True, eq=False)
class Gen:
    """A generator expression's elements, evaluated when it is created: (value, mask, dimensions
    to reduce). `free` holds the values of the names it reads then: Python binds them when it is
    consumed, so they must still be the same."""

    items: list[tuple[Any, Any, tuple[int, ...]]]
    free: dict[str, Any]
    used: bool = False


@dataclass(slots=True, eq=False)
class Once:
    """An iterator (zip, enumerate, reversed): it can be consumed once."""

    value: Any
    used: bool = False

    def take(self, node: ast.AST) -> Any:
        if self.used:
            raise refuse("an iterator is used twice", node)
        self.used = True
        return self.value

    @staticmethod
    def once(
        gen: Gen, env: dict[str, Any], node: ast.AST
    ) -> list[tuple[Any, Any, tuple[int, ...]]]:
        if gen.used:
            raise refuse("a generator is used twice", node)
        if any(env.get(k, MISSING) is not v for k, v in gen.free.items()):
            raise refuse("a generator reads a name reassigned before it is consumed", node)
        gen.used = True
        return gen.items


@dataclass(frozen=True, slots=True)
class SymRange:
    """range(len(self.taxi)) or a long range: iterating it makes a dimension."""

    r: range

    def seq(self, space: Space) -> Seq:
        h = space.new(len(self.r))
        return Seq(h, Arr(np.arange(self.r.start, self.r.stop, self.r.step), (h,)), len(self.r))


def simple(v: Any) -> bool:
    """A value that can live over loop dimensions (numbers, arrays, records, forms, tuples)."""
    t = type(v)
    if t is tuple:
        return all(simple(x) for x in v)
    return t in (Arr, Rec, Lin, Quad, LocalDict, str, type(None)) or t in NUMS


def is_range(a: np.ndarray, n: int) -> bool:
    return a.ndim == 1 and len(a) == n and (n == 0 or (a[0] == 0 and bool(np.all(np.diff(a) == 1))))


def py_number(x: Any) -> Any:
    """A numpy scalar as the Python number the context would hold (integral floats as int)."""
    v = x.item() if isinstance(x, np.generic) else x
    if type(v) is float and v.is_integer():
        return int(v)
    return v
