"""What a proposer is asked (one prompt of one step of one individual) and what it answers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from modevolve.prompts.blocks import ParentInfo
from modevolve.prompts.compose import OPERATORS, Prompt
from modevolve.sim.state import PlanningState

__all__ = ["ParentInfo", "Proposal", "ProposalRequest", "Proposer"]


@dataclass(frozen=True, eq=False)
class ProposalRequest:
    """One query: the prompt of decision step `step` of individual `individual`.

    `sample` numbers repeated draws of the same prompt (retries, several answers); `rng_seed` is
    the caller's seed for this query, used by proposers that draw at random.
    """

    prompt: Prompt
    state: PlanningState
    operator: str
    parent: ParentInfo | None
    individual: int
    step: int
    sample: int = 0
    rng_seed: int = 0

    def __post_init__(self) -> None:
        if self.operator not in OPERATORS:
            raise ValueError(f"operator must be one of {OPERATORS}, got {self.operator!r}")
        for name in ("individual", "step", "sample", "rng_seed"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name} must be an int >= 0, got {value!r}")


@dataclass(frozen=True, slots=True)
class Proposal:
    """An answer: the raw `text` (to be extracted and checked like any LLM answer), who wrote it
    (`proposer`, a label), its cost, and `error` when no answer could be obtained (then `text`
    is empty and the caller falls back to the default objective, recording why).

    `reasoning` holds a model's separate thinking, if any; `notes` remarks of the proposer.
    """

    text: str
    proposer: str
    prompt_tokens: int = 0
    completion_tokens: int = 0
    latency_s: float = 0.0
    cached: bool = False
    error: str | None = None
    reasoning: str = ""
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.error is None


@runtime_checkable
class Proposer(Protocol):
    """Anything that answers prompts: an LLM, the offline proposer, recorded answers."""

    #: Short identifier (`llm`, `offline`, `replay`).
    name: str
    #: What the records and reports call it (e.g. "offline proposer (no LLM)").
    label: str

    def propose(self, req: ProposalRequest) -> Proposal: ...
