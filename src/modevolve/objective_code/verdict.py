"""Verdicts on LLM objective answers, as data: what went wrong, where, what to tell the model."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

from modevolve.errors import ModevolveError

#: Every error kind a verdict can carry, in the order the error-rate table lists them.
ERROR_KINDS: tuple[str, ...] = (
    "extraction",
    "syntax",
    "forbidden",
    "unknown_name",
    "type",
    "nonlinear",
    "too_large",
    "timeout",
    "solver",
)


@dataclass(frozen=True, slots=True)
class Verdict:
    """The outcome of extracting, checking and (optionally) building one answer.

    `message_llm` is written for the model (what to write instead); `message` for a person
    (it names the line). `notes` lists repairs and leniencies applied on the way (dropped imports,
    dedent, a product Gurobi would refuse but the solver layer linearises exactly, ...).
    """

    ok: bool
    error_kind: str | None = None
    message_llm: str = ""
    message: str = ""
    line: int | None = None
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.ok != (self.error_kind is None):
            raise ValueError("a Verdict is ok exactly when it has no error_kind")
        if self.error_kind is not None and self.error_kind not in ERROR_KINDS:
            raise ValueError(f"unknown error kind {self.error_kind!r}; known: {ERROR_KINDS}")

    @classmethod
    def success(cls, notes: Iterable[str] = (), message: str = "ok") -> Verdict:
        """An accepted answer."""
        return cls(True, None, "", message, None, tuple(notes))

    @classmethod
    def failure(
        cls,
        kind: str,
        message_llm: str,
        line: int | None = None,
        notes: Iterable[str] = (),
    ) -> Verdict:
        """A refusal; `message` becomes "<kind>: line <n>: <message_llm>"."""
        where = f"line {line}: " if line is not None else ""
        return cls(False, kind, message_llm, f"{kind}: {where}{message_llm}", line, tuple(notes))

    def with_notes(self, notes: Iterable[str]) -> Verdict:
        """The same verdict with `notes` prepended (earlier stages come first)."""
        merged = tuple(dict.fromkeys((*notes, *self.notes)))
        return Verdict(self.ok, self.error_kind, self.message_llm, self.message, self.line, merged)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return {
            "ok": self.ok,
            "error_kind": self.error_kind,
            "message": self.message,
            "message_llm": self.message_llm,
            "line": self.line,
            "notes": list(self.notes),
        }


class ObjectiveCodeError(ModevolveError, ValueError):
    """An answer was refused; `verdict` says why (kind, line, message for the LLM)."""

    def __init__(self, verdict: Verdict) -> None:
        super().__init__(verdict.message)
        self.verdict = verdict

    @classmethod
    def of(cls, kind: str, message_llm: str, line: int | None = None) -> ObjectiveCodeError:
        """Shorthand for ObjectiveCodeError(Verdict.failure(...))."""
        return cls(Verdict.failure(kind, message_llm, line))


@dataclass(slots=True)
class ErrorTally:
    """Counts of verdicts per error kind; `rate()` is the paper's #invalid / #responses."""

    total: int = 0
    counts: Counter[str] = field(default_factory=Counter)

    def add(self, verdict: Verdict) -> None:
        """Count one response."""
        self.total += 1
        if not verdict.ok:
            self.counts[verdict.error_kind or "solver"] += 1

    def extend(self, verdicts: Iterable[Verdict]) -> None:
        for v in verdicts:
            self.add(v)

    @property
    def invalid(self) -> int:
        return sum(self.counts.values())

    def rate(self, kind: str | None = None) -> float:
        """Fraction of responses that failed (with `kind`: that failed with this kind)."""
        if self.total == 0:
            return 0.0
        return (self.invalid if kind is None else self.counts.get(kind, 0)) / self.total

    def as_row(self) -> dict[str, float | int]:
        """Responses, invalid, one count per error kind and the error rate (a table row)."""
        row: dict[str, float | int] = {"responses": self.total, "invalid": self.invalid}
        row.update({k: self.counts.get(k, 0) for k in ERROR_KINDS})
        row["error_rate"] = self.rate()
        return row
