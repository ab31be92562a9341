"""Exceptions with messages written for the person who made the input."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pydantic import BaseModel, ValidationError


class ModevolveError(Exception):
    """Base of every error the package raises on purpose; the CLI prints it as one line."""


class DataError(ModevolveError, ValueError):
    """A data file or value is malformed: the message names the file, row and column."""


class PlanError(ModevolveError, ValueError):
    """A planner returned a plan the simulator cannot execute."""


class SolverError(ModevolveError, RuntimeError):
    """A solver backend failed or is unavailable."""


class MissingDependencyError(ModevolveError, ImportError):
    """An optional extra is not installed; the message names the `pip install` to run."""


class SettingsError(ModevolveError, ValueError):
    """A setting outside its allowed values (a flag, a TOML entry, a constructor argument)."""


_BOUND_ERRORS = frozenset({"greater_than", "greater_than_equal", "less_than", "less_than_equal"})


def bounds_text(model: type[BaseModel], field: str) -> str:
    """`must be in [0, 2]`, `must be >= 1`, ...: the range of a numeric field in words."""
    lo = hi = None
    lo_open = hi_open = False
    for m in model.model_fields[field].metadata:
        for attr, is_lo, is_open in (("ge", 1, 0), ("gt", 1, 1), ("le", 0, 0), ("lt", 0, 1)):
            bound = getattr(m, attr, None)
            if bound is None:
                continue
            if is_lo:
                lo, lo_open = bound, bool(is_open)
            else:
                hi, hi_open = bound, bool(is_open)
    if lo is not None and hi is not None:
        return f"must be in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"must be {'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"must be {'<' if hi_open else '<='} {hi:g}"
    return "is out of range"


def explain_invalid(
    error: ValidationError, model: type[BaseModel], sources: Mapping[str, str]
) -> str:
    """A settings model's validation error as one line, each bad value as it was given:
    `SOURCE: field must be ...`, where `sources[field]` says where the value came from
    (`MODEVOLVE_LLM_TEMPERATURE=5`, `c.toml: [llm] temperature = 5`, `--temperature 5`)."""
    parts = []
    for item in error.errors():
        msg = item["msg"].removeprefix("Value error, ")
        if not item["loc"]:
            parts.append(msg)
            continue
        field = str(item["loc"][0])
        value = item.get("input")
        where = sources.get(field) or f"{field} = {value!r}"
        if item["type"] in _BOUND_ERRORS and field in model.model_fields:
            rule = bounds_text(model, field)
        elif msg.startswith("must "):
            rule = msg
        else:
            rule = f"is not valid ({msg})"
        parts.append(f"{where}: {field} {rule}")
    return "; ".join(parts)
