"""Runtime values of the objective interpreter: the objects programs see, sentinels, keys.

`self` and its tables, `self.model`, the gurobipy/math namespaces and callables are the
interpreter's own types; attribute access on them goes through `interpret_tables`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from modevolve.objective_code.context import ObjectiveContext, PassengerInfo, TaxiInfo, ZoneMatrix
from modevolve.objective_code.verdict import ObjectiveCodeError

MISSING = object()
BREAK = object()
CONTINUE = object()
RETURN = object()
NUM_TYPES = frozenset({int, float, bool})
SEQ_TYPES = frozenset({list, tuple, str})


def refuse(kind: str, message: str, line: int | None) -> ObjectiveCodeError:
    return ObjectiveCodeError.of(kind, message, line)


# ------------------------------------------------------------------------------------------------
# runtime objects seen by programs


class _ReadOnly(Mapping[Any, Any]):
    """A read-only mapping over `_data` (a key that cannot be hashed is simply not in it)."""

    __slots__ = ("_data",)

    _data: Mapping[Any, Any]

    def __iter__(self) -> Any:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __contains__(self, key: object) -> bool:
        try:
            return key in self._data
        except TypeError:
            return False


class Table(_ReadOnly):
    """Read-only `self.taxi` / `self.passenger`: id -> record, with helpful missing-key errors."""

    __slots__ = ("_label", "_records")

    def __init__(self, label: str, records: Mapping[Any, Any]) -> None:
        self._label = label
        self._records = MappingProxyType(dict(records))
        self._data = self._records

    def __getitem__(self, key: Any) -> Any:
        try:
            return self._records[key]
        except (KeyError, TypeError):
            ids = list(self._records)[:8]
            raise refuse(
                "type",
                f"self.{self._label} has no key {key!r:.40}; its keys are {self._label} ids "
                f"such as {ids} (iterate self.{self._label}.keys()).",
                None,
            ) from None


class YTable(_ReadOnly):
    """Read-only `self.y`: (taxi id, passenger id) -> variable or value."""

    __slots__ = ("_y",)

    def __init__(self, y: Mapping[tuple[Any, Any], Any]) -> None:
        self._y = y
        self._data = y

    def __getitem__(self, key: Any) -> Any:
        try:
            return self._y[key]
        except (KeyError, TypeError):
            pass
        if not (isinstance(key, tuple) and len(key) == 2):
            raise refuse(
                "type",
                f"self.y[{key!r:.40}] is not a variable: index the assignment variables as "
                "self.y[v, p] with a taxi id v and a passenger id p (not self.y[v][p]).",
                None,
            )
        raise refuse(
            "type",
            f"self.y has no variable for (v, p) = {key!r:.60}: v must be a taxi id from "
            "self.taxi.keys() and p a passenger id from self.passenger.keys().",
            None,
        )


class SelfView:
    __slots__ = (
        "M",
        "distMatrix",
        "forecast",
        "freed",
        "idle",
        "model",
        "passenger",
        "shortfall",
        "supply",
        "target",
        "taxi",
        "time",
        "window",
        "y",
    )

    def __init__(self, context: ObjectiveContext, model: ModelProxy) -> None:
        zones = context.zones  # a repositioning step's zones (only its entry point reads them)
        self.forecast = MISSING if zones is None else zones.forecast
        self.idle = MISSING if zones is None else zones.idle
        self.supply = MISSING if zones is None else zones.supply
        self.target = MISSING if zones is None else zones.target
        self.freed = MISSING if zones is None else zones.freed
        self.time = MISSING if zones is None else zones.time
        self.window = MISSING if zones is None else zones.window
        self.shortfall = MISSING if zones is None else zones.shortfall
        self.y = YTable(context.y)
        self.distMatrix = context.distMatrix
        self.taxi = Table("taxi", {t.id: t for t in context.taxis})
        self.passenger = Table("passenger", {p.id: p for p in context.passengers})
        self.M = context.M
        self.model = model


class ModelProxy:
    """`self.model`: records setObjective calls; nothing else."""

    __slots__ = ("calls",)

    def __init__(self) -> None:
        self.calls: list[tuple[Any, int, int | None]] = []


@dataclass(frozen=True, slots=True)
class Namespace:
    label: str
    members: Mapping[str, Any]


class Builtin:
    """A function a program may call: `fn(run, args, kwargs, line)`."""

    __slots__ = ("fn", "name")

    def __init__(self, name: str, fn: Callable[..., Any]) -> None:
        self.name = name
        self.fn = fn

    def call(self, run: object, args: list[Any], kwargs: dict[str, Any], line: int) -> Any:
        return self.fn(run, args, kwargs, line)


class Bound:
    """A method bound to one of the interpreter's objects: `fn(run, obj, args, kwargs, line)`."""

    __slots__ = ("fn", "name", "obj")

    def __init__(self, name: str, obj: Any, fn: Callable[..., Any]) -> None:
        self.name = name
        self.obj = obj
        self.fn = fn

    def call(self, run: object, args: list[Any], kwargs: dict[str, Any], line: int) -> Any:
        return self.fn(run, self.obj, args, kwargs, line)


CONTAINERS = frozenset({dict, set, frozenset, range, MappingProxyType, Table, YTable, ZoneMatrix})


def describe(value: Any) -> str:
    t = type(value)
    if t in NUM_TYPES:
        return f"the number {value!r:.20}"
    if t is TaxiInfo:
        return "a taxi record (self.taxi[v])"
    if t is PassengerInfo:
        return "a passenger record (self.passenger[p])"
    if t in (list, tuple, dict, str, set):
        return f"a {t.__name__} of length {len(value)}"
    if t is Table:
        return "a table (self.taxi / self.passenger)"
    if t is YTable:
        return "self.y"
    if t is ZoneMatrix:
        return "self.distMatrix"
    if t is Namespace:
        return f"the module {value.label}"
    if t is Builtin or t is Bound:
        return f"the function {value.name}"
    return f"a value of type {t.__name__}"


#: Tuples nested deeper than this are refused as keys: CPython hashes tuples recursively
#: without a recursion guard, so hashing a tuple nested ~10**5 deep crashes the process.
MAX_KEY_NESTING = 16


def flat_key(key: Any, line: int | None) -> Any:
    """`key`, after checking that it is not a deeply nested tuple (before anything hashes it)."""
    if type(key) is tuple:
        stack = [(key, 1)]
        while stack:
            obj, depth = stack.pop()
            for item in obj:
                if type(item) is tuple:
                    if depth >= MAX_KEY_NESTING:
                        raise refuse(
                            "too_large",
                            f"a tuple nested more than {MAX_KEY_NESTING} deep cannot be a key.",
                            line,
                        )
                    stack.append((item, depth + 1))
    return key
