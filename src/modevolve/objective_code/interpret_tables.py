"""What names and attributes mean in the interpreter: tables built from the allow-list, and
attribute, item and item-assignment access on the interpreter's own objects."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

from modevolve.objective_code.allowlist import (
    BUILTINS,
    GRB_VALUES,
    GUROBI_ATTRS,
    MATH_CONST_VALUES,
    MATH_FUNCS,
    METHODS,
    MODEL_METHODS,
    PASSENGER_FIELDS,
    REPOSITION_ATTRS,
    SELF_ATTRS,
    TAXI_FIELDS,
    resolve_kind,
)
from modevolve.objective_code.context import PassengerInfo, TaxiInfo, ZoneMatrix
from modevolve.objective_code.interpret_builtins import (
    BUILTIN_IMPL,
    GUROBI_FUNCTIONS,
    MAPPING_METHODS,
    MATH_IMPL,
    MODEL_IMPL,
    OTHER_METHODS,
)
from modevolve.objective_code.interpret_run import Run, hashable
from modevolve.objective_code.interpret_values import (
    Bound,
    Builtin,
    ModelProxy,
    Namespace,
    SelfView,
    Table,
    YTable,
    describe,
    flat_key,
    refuse,
)
from modevolve.objective_code.verdict import ObjectiveCodeError

# Every table below is built from the allow-list (`allowlist.py`), and `_verify_tables` refuses
# to import if an implementation is missing or one exists for a name the allow-list does not
# declare: the checker, this interpreter and the prompt cannot disagree.
_GRB = Namespace("GRB", dict(GRB_VALUES))
_GUROBI_IMPL: dict[str, Any] = {
    **{name: Builtin(f"gb.{name}", fn) for name, fn in GUROBI_FUNCTIONS.items()},
    "GRB": _GRB,
}
_GUROBI = Namespace("gurobipy", {name: _GUROBI_IMPL[name] for name in GUROBI_ATTRS})
_MATH = Namespace(
    "math",
    {
        **{n: Builtin(f"math.{n}", MATH_IMPL[n]) for n in MATH_FUNCS},
        **MATH_CONST_VALUES,
    },
)
BUILTIN_FUNCTIONS: dict[str, Builtin] = {
    name: Builtin(name, BUILTIN_IMPL[name]) for name in BUILTINS
}
SELF_ATTR_SET = frozenset(SELF_ATTRS) | frozenset(REPOSITION_ATTRS)
_MODEL_METHODS = {name: MODEL_IMPL[name] for name in MODEL_METHODS}


def _verify_tables() -> None:
    """Raise if these tables and the allow-list disagree (a programming error)."""
    pairs = {
        "builtins": (set(BUILTIN_IMPL), set(BUILTINS)),
        "gurobipy": (set(_GUROBI_IMPL), set(GUROBI_ATTRS)),
        "self": (set(SelfView.__slots__), set(SELF_ATTRS) | set(REPOSITION_ATTRS)),
        "self.model": (set(MODEL_IMPL), set(MODEL_METHODS)),
        "methods": ({*MAPPING_METHODS, *OTHER_METHODS}, set(METHODS)),
    }
    for what, (implemented, declared) in pairs.items():
        if implemented != declared:
            raise RuntimeError(
                f"interpreter and allow-list disagree on {what}: {sorted(implemented ^ declared)}"
            )


_verify_tables()


_NAMESPACES: dict[str, Namespace] = {"gurobi": _GUROBI, "GRB": _GRB, "math": _MATH}


def _member(space: str, name: str) -> Any:
    if space == "builtin":
        return BUILTIN_FUNCTIONS[name]
    return (_GUROBI if space == "gurobi" else _MATH).members[name]


def global_value(kind: str) -> Any:
    """What a free name of `kind` (see `CheckedProgram.globals`) denotes."""
    return resolve_kind(kind, _NAMESPACES, _member)


def get_attr(run: Run, obj: Any, name: str, line: int | None) -> Any:
    """The attribute `name` of one of the interpreter's own objects (explicit tables only)."""
    t = type(obj)
    if t is TaxiInfo and name in TAXI_FIELDS:
        return getattr(obj, name)
    if t is PassengerInfo and name in PASSENGER_FIELDS:
        return getattr(obj, name)
    if t is SelfView and name in SELF_ATTR_SET:
        return getattr(obj, name)
    if t is Namespace and name in obj.members:
        return obj.members[name]
    if t is ModelProxy and name in _MODEL_METHODS:
        return Bound(f"self.model.{name}", obj, _MODEL_METHODS[name])
    if (
        t in (dict, Table, ZoneMatrix, MappingProxyType) or t is YTable
    ) and name in MAPPING_METHODS:
        return Bound(f".{name}", obj, MAPPING_METHODS[name])
    if t is YTable and name == "sum":
        return Bound("self.y.sum", obj, OTHER_METHODS["sum"])
    if t is list and name in ("append", "extend"):
        return Bound(f".{name}", obj, OTHER_METHODS[name])
    hint = ""
    if name in TAXI_FIELDS + PASSENGER_FIELDS and t in (int, str):
        hint = (
            f" (write self.taxi[v].{name} or self.passenger[p].{name}: loop variables are ids, "
            "not records)"
        )
    raise refuse("type", f"{describe(obj)} has no attribute `.{name}`{hint}.", line)


def get_item(run: Run, obj: Any, key: Any, line: int | None) -> Any:
    t = type(obj)
    if t is YTable or t is ZoneMatrix or t is Table or t in (dict, MappingProxyType):
        flat_key(key, line)
        if run.is_expr(key):
            hashable(run, key, line)
        try:
            return obj[key]
        except ObjectiveCodeError as exc:
            raise ObjectiveCodeError.of("type", exc.verdict.message_llm, line) from None
        except KeyError:
            where = "self.distMatrix" if t is ZoneMatrix else "the dict"
            hint = ""
            if t is ZoneMatrix:
                hint = (
                    "; index it by zone ids such as self.taxi[v].start_pos and "
                    "self.passenger[p].origin"
                )
            raise refuse("type", f"{where} has no key {key!r:.40}{hint}.", line) from None
        except TypeError:
            raise refuse("type", f"{describe(key)} cannot be used as a key.", line) from None
    if t in (list, tuple, str, range):
        if type(key) is slice:
            for part in (key.start, key.stop, key.step):
                if part is not None and type(part) not in (int, bool):
                    raise refuse("type", "slice bounds must be integers.", line)
            result = obj[key]
            run.charge(len(result), line)
            return result
        if type(key) not in (int, bool):
            raise refuse(
                "type", f"{describe(obj)} must be indexed by an integer, not {describe(key)}.",
                line,
            )  # fmt: skip
        try:
            return obj[key]
        except IndexError:
            raise refuse(
                "type", f"index {key} is out of range for {describe(obj)}.", line
            ) from None
    if t in (TaxiInfo, PassengerInfo) and key in TAXI_FIELDS + PASSENGER_FIELDS:
        raise refuse(
            "type", f"records are not dicts: write .{key} (e.g. self.taxi[v].{key}).", line
        )
    raise refuse("type", f"{describe(obj)} cannot be indexed.", line)


def set_item(run: Run, obj: Any, key: Any, value: Any, line: int | None) -> None:
    t = type(obj)
    if t is dict:
        flat_key(key, line)
        if key not in obj and len(obj) >= run.limits.max_container:
            raise refuse("too_large", f"a dict exceeds {run.limits.max_container} keys.", line)
        obj[hashable(run, key, line)] = value
        return
    if t is list:
        if type(key) not in (int, bool):
            raise refuse("type", "list indices must be integers.", line)
        try:
            obj[key] = value
        except IndexError:
            raise refuse(
                "type", f"index {key} is out of range for {describe(obj)}.", line
            ) from None
        return
    raise refuse(
        "forbidden",
        f"cannot write into {describe(obj)}: only local lists and dicts can be modified "
        "(self.* data is read-only).",
        line,
    )
