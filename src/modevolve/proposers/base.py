"""The one seam from proposer to fitness: what a proposer is asked and what it answers.

Every search (the hybrid's objective code, FunSearch/EoH priority functions) talks to its
proposer through `Proposer[R]`, generic over the request type `R`: the hybrid asks with a
`ProposalRequest` (one prompt of one decision step of one individual), the baselines with a
`SearchRequest` (`baselines.llm_search.search`). Both requests carry the chat `messages`, the
`sample` number of the draw and a `where` label for logs, which is all the LLM adapter reads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Protocol, TypeVar, runtime_checkable

from modevolve.prompts.blocks import ParentInfo
from modevolve.prompts.compose import OPERATORS, Prompt
from modevolve.sim.state import PlanningState

__all__ = [
    "OFFLINE_LABEL",
    "Concurrency",
    "LibraryProposer",
    "ObjectiveProposer",
    "ParentInfo",
    "Proposal",
    "ProposalRequest",
    "Proposer",
    "Request",
    "check_counters",
    "concurrency_of",
]

#: What records and reports call the offline proposers of both stacks.
OFFLINE_LABEL = "offline proposer (no LLM)"

#: How evaluations of a proposer run: "thread" when it waits on I/O (an LLM endpoint, files),
#: "process" when it computes (the offline proposers), so evaluations need their own cores.
Concurrency = Literal["thread", "process"]


def check_counters(obj: object, *names: str) -> None:
    """ValueError unless every named attribute of `obj` is an int >= 0 (not a bool)."""
    for name in names:
        value = getattr(obj, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ValueError(f"{name} must be an int >= 0, got {value!r}")


@runtime_checkable
class Request(Protocol):
    """What every request offers the LLM adapter: the chat, the draw's number, a log label."""

    @property
    def messages(self) -> list[dict[str, Any]]: ...

    @property
    def sample(self) -> int: ...

    @property
    def where(self) -> str: ...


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
        check_counters(self, "individual", "step", "sample", "rng_seed")

    @property
    def messages(self) -> list[dict[str, Any]]:
        return self.prompt.messages

    @property
    def where(self) -> str:
        return f"individual {self.individual}, step {self.step}"


@dataclass(frozen=True, slots=True)
class Proposal:
    """An answer: the raw `text` (to be extracted and checked like any LLM answer), who wrote it
    (`proposer`, a label), its cost, and `error` when no answer could be obtained (then `text`
    is empty and the caller falls back, recording why).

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


R_contra = TypeVar("R_contra", contravariant=True)


@runtime_checkable
class Proposer(Protocol[R_contra]):
    """Anything that answers requests of type `R` with text: an LLM, an offline proposer,
    recorded answers. `Proposer[ProposalRequest]` writes level-1 objective code (the hybrid),
    `Proposer[SearchRequest]` priority functions (FunSearch/EoH)."""

    #: Short identifier (`llm`, `offline`, `replay`).
    name: str
    #: What the records and reports call it (e.g. `OFFLINE_LABEL`).
    label: str
    #: Whether its evaluations run in threads (it waits on I/O) or processes (it computes).
    concurrency: Concurrency

    def propose(self, req: R_contra, /) -> Proposal: ...


#: A proposer of the hybrid method: answers `ProposalRequest`s with objective code.
ObjectiveProposer = Proposer[ProposalRequest]


@runtime_checkable
class LibraryProposer(Protocol):
    """A proposer that draws from a named template library (the offline proposer): a preset
    other than `paper` asks it for the preset's library (`dispatch.presets`)."""

    def with_library(self, library: str) -> LibraryProposer: ...


def concurrency_of(proposer: object) -> Concurrency:
    """The proposer's declared concurrency; "thread" (safe for any proposer) when undeclared."""
    kind = getattr(proposer, "concurrency", "thread")
    return "process" if kind == "process" else "thread"
