"""Exceptions with messages written for the person who made the input."""

from __future__ import annotations

from typing import Literal, get_args


class ModevolveError(Exception):
    """Base of every error the package raises on purpose; the CLI prints it as one line."""


#: Why a run stops: the LLM endpoint is lost (`endpoint_down`), the budget of paid calls or tokens
#: is spent (`budget`), a replay-only run asked for a reply its cache does not hold
#: (`cache_miss`), or recorded answers have none for a request (`replay`).
StopKind = Literal["endpoint_down", "budget", "cache_miss", "replay"]
STOP_KINDS: frozenset[StopKind] = frozenset(get_args(StopKind))


class RunStopped(ModevolveError):
    """Base of the errors that stop a whole run instead of failing one answer or one individual:
    the run ends cleanly and a resume continues from the last finished individual. `kind` says
    why; callers decide by it (or by the class), never by the message."""

    kind: StopKind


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
