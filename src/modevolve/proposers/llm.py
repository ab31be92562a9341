"""The LLM adapter of both stacks: a request's chat goes to an `LLMClient`, its reply comes back
as a `Proposal` (text, tokens, latency, whether the cache answered). `LLMClient` does the
caching and the token budget; this module only maps replies and failures."""

from __future__ import annotations

import logging
from typing import Any, Generic, Protocol, TypeVar

from modevolve.errors import STOP_KINDS, RunStopped, StopKind
from modevolve.llm import LLMError
from modevolve.proposers.base import Concurrency, Proposal, ProposalRequest, Request

logger = logging.getLogger(__name__)

R = TypeVar("R", bound=Request)


class _Completes(Protocol):
    """Something that completes a chat (an `LLMClient`, or a test's fake)."""

    def complete(self, messages: list[dict[str, Any]], *, sample: int = 0) -> Any: ...


def model_label(client: object) -> str:
    """`LLM <model>` from the client's settings, else `LLM`."""
    model = getattr(getattr(client, "settings", None), "model", None)
    return f"LLM {model}" if model else "LLM"


class LLMAdapter(Generic[R]):
    """Asks `client` (an `LLMClient`, or anything with its `complete`) for each request.

    An ordinary `LLMError` (connection, HTTP, empty answer, ...) becomes a `Proposal` with empty
    text and `error` set, so that the caller falls back and records why; a `RunStopped` whose
    kind is in `stops_on` is re-raised so that the caller stops cleanly.
    """

    name = "llm"
    concurrency: Concurrency = "thread"
    stops_on: frozenset[StopKind] = STOP_KINDS

    def __init__(self, client: _Completes, *, label: str | None = None) -> None:
        self.client = client
        self.label = model_label(client) if label is None else label

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.client!r})"

    def propose(self, req: R) -> Proposal:
        try:
            reply = self.client.complete(req.messages, sample=req.sample)
        except LLMError as e:
            if isinstance(e, RunStopped) and e.kind in self.stops_on:
                raise
            kind = getattr(e, "kind", "llm")
            logger.warning("LLM call failed (%s): %s", req.where, e)
            return Proposal(text="", proposer=self.label, error=f"{kind}: {e}")
        text = reply.text or getattr(reply, "raw_text", "") or ""
        return Proposal(
            text=text,
            proposer=self.label,
            prompt_tokens=int(reply.prompt_tokens),
            completion_tokens=int(reply.completion_tokens),
            latency_s=float(reply.latency_s),
            cached=bool(reply.cached),
            error=None if text.strip() else "empty: the model returned no text",
            reasoning=getattr(reply, "reasoning", "") or "",
        )


class LLMProposer(LLMAdapter[ProposalRequest]):
    """The hybrid's LLM proposer: objective code for one decision step of one individual.
    Every `RunStopped` kind (budget, cache miss, endpoint down) stops the run."""
