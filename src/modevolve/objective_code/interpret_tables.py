"""What names and attributes mean in the interpreter: tables built from the allow-list, and
attribute, item and item-assignment access on the interpreter's own objects."""

from __future__ import annotations

from collections.abc import Callable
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
    SELF_ATTRS,
    TAXI_FIELDS,
    resolve_kind,
)
from modevolve.objective_code.context import PassengerInfo, TaxiInfo, ZoneMatrix
from modevolve.objective_code.interpret_builtins import (
    _b_abs,
    _b_anyall,
    _b_bool,
    _b_collect,
    _b_convert,
    _b_dict,
    _b_enumerate,
    _b_len,
    _b_minmax,
    _b_pow,
    _b_print,
    _b_range,
    _b_reversed,
    _b_round,
    _b_set,
    _b_sorted,
    _b_sum,
    _b_zip,
    _g_abs,
    _g_linexpr,
    _g_maxmin,
    _g_quicksum,
    _m_append,
    _m_extend,
    _m_get,
    _m_set_objective,
    _m_update,
    _m_view,
    _m_ysum,
    _math,
)
from modevolve.objective_code.interpret_run import _Run
from modevolve.objective_code.interpret_values import (
    YTable,
    _Bound,
    _Builtin,
    _describe,
    _flat_key,
    _hashable,
    _ModelProxy,
    _Namespace,
    _SelfView,
    _Table,
    refuse,
)
from modevolve.objective_code.verdict import ObjectiveCodeError

# Every table below is built from the allow-list (`allowlist.py`), and `_verify_tables` refuses
# to import if an implementation is missing or one exists for a name the allow-list does not
# declare: the checker, this interpreter and the prompt cannot disagree.
_GRB = _Namespace("GRB", dict(GRB_VALUES))
_GUROBI_IMPL: dict[str, Any] = {
    "quicksum": _Builtin("gb.quicksum", _g_quicksum),
    "max_": _Builtin("gb.max_", _g_maxmin("gb.max_", max, "max_")),
    "min_": _Builtin("gb.min_", _g_maxmin("gb.min_", min, "min_")),
    "abs_": _Builtin("gb.abs_", _g_abs),
    "LinExpr": _Builtin("gb.LinExpr", _g_linexpr),
    "QuadExpr": _Builtin("gb.QuadExpr", _g_linexpr),
    "GRB": _GRB,
}
_GUROBI = _Namespace("gurobipy", {name: _GUROBI_IMPL[name] for name in GUROBI_ATTRS})
_MATH = _Namespace(
    "math",
    {
        **{n: _Builtin(f"math.{n}", _math(n)) for n in MATH_FUNCS},
        **MATH_CONST_VALUES,
    },
)
_BUILTIN_IMPL: dict[str, Callable[..., Any]] = {
    "sum": _b_sum,
    "max": _b_minmax("max", max, "gb.max_"),
    "min": _b_minmax("min", min, "gb.min_"),
    "abs": _b_abs,
    "len": _b_len,
    "range": _b_range,
    "zip": _b_zip,
    "enumerate": _b_enumerate,
    "float": _b_convert("float", float),
    "int": _b_convert("int", int),
    "round": _b_round,
    "sorted": _b_sorted,
    "list": _b_collect("list", list),
    "tuple": _b_collect("tuple", tuple),
    "set": _b_set,
    "dict": _b_dict,
    "any": _b_anyall("any", True),
    "all": _b_anyall("all", False),
    "pow": _b_pow,
    "reversed": _b_reversed,
    "bool": _b_bool,
    "print": _b_print,
}
BUILTIN_FUNCTIONS: dict[str, _Builtin] = {
    name: _Builtin(name, _BUILTIN_IMPL[name]) for name in BUILTINS
}
_SELF_ATTRS = frozenset(SELF_ATTRS)
_MODEL_IMPL: dict[str, Callable[..., Any]] = {
    "setObjective": _m_set_objective,
    "update": _m_update,
}
_MODEL_METHODS = {name: _MODEL_IMPL[name] for name in MODEL_METHODS}
_MAPPING_METHODS = {
    "keys": _m_view("keys"),
    "values": _m_view("values"),
    "items": _m_view("items"),
    "get": _m_get,
}
#: Methods of other objects: `self.y.sum`, and `.append`/`.extend` of local lists.
_OTHER_METHODS = ("sum", "append", "extend")


def _verify_tables() -> None:
    """Raise if these tables and the allow-list disagree (a programming error)."""
    pairs = {
        "builtins": (set(_BUILTIN_IMPL), set(BUILTINS)),
        "gurobipy": (set(_GUROBI_IMPL), set(GUROBI_ATTRS)),
        "self": (set(_SelfView.__slots__), set(SELF_ATTRS)),
        "self.model": (set(_MODEL_IMPL), set(MODEL_METHODS)),
        "methods": ({*_MAPPING_METHODS, *_OTHER_METHODS}, set(METHODS)),
    }
    for what, (implemented, declared) in pairs.items():
        if implemented != declared:
            raise RuntimeError(
                f"interpreter and allow-list disagree on {what}: {sorted(implemented ^ declared)}"
            )


_verify_tables()


_NAMESPACES: dict[str, _Namespace] = {"gurobi": _GUROBI, "GRB": _GRB, "math": _MATH}


def _member(space: str, name: str) -> Any:
    if space == "builtin":
        return BUILTIN_FUNCTIONS[name]
    return (_GUROBI if space == "gurobi" else _MATH).members[name]


def _global_value(kind: str) -> Any:
    """What a free name of `kind` (see `CheckedProgram.globals`) denotes."""
    return resolve_kind(kind, _NAMESPACES, _member)


def get_attr(run: _Run, obj: Any, name: str, line: int | None) -> Any:
    """The attribute `name` of one of the interpreter's own objects (explicit tables only)."""
    t = type(obj)
    if t is TaxiInfo and name in TAXI_FIELDS:
        return getattr(obj, name)
    if t is PassengerInfo and name in PASSENGER_FIELDS:
        return getattr(obj, name)
    if t is _SelfView and name in _SELF_ATTRS:
        return getattr(obj, name)
    if t is _Namespace and name in obj.members:
        return obj.members[name]
    if t is _ModelProxy and name in _MODEL_METHODS:
        return _Bound(f"self.model.{name}", obj, _MODEL_METHODS[name])
    if (
        t in (dict, _Table, ZoneMatrix, MappingProxyType) or t is YTable
    ) and name in _MAPPING_METHODS:
        return _Bound(f".{name}", obj, _MAPPING_METHODS[name])
    if t is YTable and name == "sum":
        return _Bound("self.y.sum", obj, _m_ysum)
    if t is list and name == "append":
        return _Bound(".append", obj, _m_append)
    if t is list and name == "extend":
        return _Bound(".extend", obj, _m_extend)
    hint = ""
    if name in TAXI_FIELDS + PASSENGER_FIELDS and t in (int, str):
        hint = (
            f" (write self.taxi[v].{name} or self.passenger[p].{name}: loop variables are ids, "
            "not records)"
        )
    raise refuse("type", f"{_describe(obj)} has no attribute `.{name}`{hint}.", line)


def get_item(run: _Run, obj: Any, key: Any, line: int | None) -> Any:
    t = type(obj)
    if t is YTable or t is ZoneMatrix or t is _Table or t in (dict, MappingProxyType):
        _flat_key(key, line)
        if run.is_expr(key):
            _hashable(run, key, line)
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
            raise refuse("type", f"{_describe(key)} cannot be used as a key.", line) from None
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
                "type", f"{_describe(obj)} must be indexed by an integer, not {_describe(key)}.",
                line,
            )  # fmt: skip
        try:
            return obj[key]
        except IndexError:
            raise refuse(
                "type", f"index {key} is out of range for {_describe(obj)}.", line
            ) from None
    if t in (TaxiInfo, PassengerInfo) and key in TAXI_FIELDS + PASSENGER_FIELDS:
        raise refuse(
            "type", f"records are not dicts: write .{key} (e.g. self.taxi[v].{key}).", line
        )
    raise refuse("type", f"{_describe(obj)} cannot be indexed.", line)


def set_item(run: _Run, obj: Any, key: Any, value: Any, line: int | None) -> None:
    t = type(obj)
    if t is dict:
        _flat_key(key, line)
        if key not in obj and len(obj) >= run.limits.max_container:
            raise refuse("too_large", f"a dict exceeds {run.limits.max_container} keys.", line)
        obj[_hashable(run, key, line)] = value
        return
    if t is list:
        if type(key) not in (int, bool):
            raise refuse("type", "list indices must be integers.", line)
        try:
            obj[key] = value
        except IndexError:
            raise refuse(
                "type", f"index {key} is out of range for {_describe(obj)}.", line
            ) from None
        return
    raise refuse(
        "forbidden",
        f"cannot write into {_describe(obj)}: only local lists and dicts can be modified "
        "(self.* data is read-only).",
        line,
    )
