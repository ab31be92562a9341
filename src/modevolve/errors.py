"""Exceptions with messages written for the person who made the input."""

from __future__ import annotations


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
