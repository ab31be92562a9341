"""The LLM proposer: sends a request's messages to an `LLMClient` and returns its answer."""

from __future__ import annotations

import logging
from typing import Any, Protocol

from modevolve.llm import LLMBudgetExceeded, LLMCacheMiss, LLMEndpointDown, LLMError
from modevolve.proposers.base import Proposal, ProposalRequest

logger = logging.getLogger(__name__)


class _Completes(Protocol):
    def complete(self, messages: list[dict[str, Any]], *, sample: int = 0) -> Any: ...


class LLMProposer:
    """Asks `client` (an `LLMClient`, or anything with its `complete`) for each prompt.

    An ordinary `LLMError` (connection, HTTP, empty answer, ...) becomes a `Proposal` with empty
    text and `error` set, so that the run falls back to the default objective and records why.
    `LLMBudgetExceeded`, `LLMCacheMiss` and `LLMEndpointDown` are re-raised: the caller stops
    cleanly.
    """

    name = "llm"

    def __init__(self, client: _Completes, *, label: str | None = None) -> None:
        self.client = client
        if label is None:
            settings = getattr(client, "settings", None)
            model = getattr(settings, "model", None)
            label = f"LLM {model}" if model else "LLM"
        self.label = label

    def __repr__(self) -> str:
        return f"LLMProposer({self.client!r})"

    def propose(self, req: ProposalRequest) -> Proposal:
        try:
            reply = self.client.complete(req.prompt.messages, sample=req.sample)
        except (LLMBudgetExceeded, LLMCacheMiss, LLMEndpointDown):
            raise
        except LLMError as e:
            kind = getattr(e, "kind", "llm")
            logger.warning(
                "LLM call failed (individual %d, step %d): %s", req.individual, req.step, e
            )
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
