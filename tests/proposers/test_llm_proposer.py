"""The LLM proposer with a fake client: messages and sample passed on, failures mapped."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import pytest

from modevolve.baselines.llm_search.search import LLMSearchProposer
from modevolve.errors import STOP_KINDS, RunStopped
from modevolve.llm import (
    LLMBudgetExceeded,
    LLMCacheMiss,
    LLMConnectionError,
    LLMEndpointDown,
    LLMError,
    LLMResponseError,
)
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE, ParentInfo
from modevolve.proposers import LLMProposer, ProposalRequest, Proposer, ReplayError

MakeRequest = Callable[..., ProposalRequest]


@dataclass(frozen=True)
class FakeReply:
    text: str
    reasoning: str = "thought"
    raw_text: str = ""
    prompt_tokens: int = 1200
    completion_tokens: int = 300
    latency_s: float = 2.5
    cached: bool = False


@dataclass
class FakeSettings:
    model: str | None = "deepseek-r1-distill-qwen-32b"


@dataclass
class FakeClient:
    answer: str = '{"obj_description": "d", "obj_code": "def dynamic_obj_func(self): ..."}'
    error: LLMError | None = None
    calls: list[tuple[list[dict[str, Any]], int]] = field(default_factory=list)
    settings: FakeSettings = field(default_factory=FakeSettings)

    def complete(self, messages: list[dict[str, Any]], *, sample: int = 0) -> FakeReply:
        self.calls.append((messages, sample))
        if self.error is not None:
            raise self.error
        return FakeReply(self.answer)


def test_sends_the_prompt_and_sample(make_request: MakeRequest) -> None:
    client = FakeClient()
    prop = LLMProposer(client)
    assert isinstance(prop, Proposer)
    assert prop.label == "LLM deepseek-r1-distill-qwen-32b"
    req = make_request("W2", ParentInfo(DEFAULT_OBJECTIVE_CODE, 5.0, ""), sample=3)
    answer = prop.propose(req)
    assert client.calls == [(req.prompt.messages, 3)]
    assert answer.ok and answer.text == client.answer and answer.proposer == prop.label
    assert (answer.prompt_tokens, answer.completion_tokens, answer.latency_s) == (1200, 300, 2.5)
    assert answer.reasoning == "thought" and not answer.cached


@pytest.mark.parametrize(
    "error",
    [LLMConnectionError("connection refused"), LLMResponseError("no content"), LLMError("x")],
)
def test_ordinary_failures_become_error_proposals(
    make_request: MakeRequest, error: LLMError
) -> None:
    answer = LLMProposer(FakeClient(error=error), label="m").propose(make_request())
    assert answer.text == "" and not answer.ok
    assert answer.error is not None and str(error) in answer.error
    assert answer.error.startswith(f"{error.kind}: ")


@pytest.mark.parametrize(
    "error", [LLMBudgetExceeded("budget of 10 calls spent"), LLMCacheMiss("miss", key="abc")]
)
def test_budget_and_cache_miss_stop_the_run(make_request: MakeRequest, error: LLMError) -> None:
    with pytest.raises(type(error)):
        LLMProposer(FakeClient(error=error)).propose(make_request())


def test_every_stop_kind_is_one_error_class() -> None:
    stops = (LLMEndpointDown, LLMBudgetExceeded, LLMCacheMiss, ReplayError)
    assert all(issubclass(c, RunStopped) for c in stops)
    assert sorted(c.kind for c in stops) == sorted(STOP_KINDS)


def test_a_lost_endpoint_stops_the_hybrid_not_a_search(make_request: MakeRequest) -> None:
    down = LLMEndpointDown("3 calls in a row failed")
    with pytest.raises(LLMEndpointDown):
        LLMProposer(FakeClient(error=down)).propose(make_request())
    assert LLMSearchProposer.stops_on == STOP_KINDS - {"endpoint_down"}

    class GoesOn(LLMProposer):
        stops_on = LLMSearchProposer.stops_on

    answer = GoesOn(FakeClient(error=down), label="m").propose(make_request())
    assert answer.error == f"endpoint_down: {down}"


def test_empty_answer_is_an_error(make_request: MakeRequest) -> None:
    answer = LLMProposer(FakeClient(answer="   ")).propose(make_request())
    assert answer.error is not None and answer.error.startswith("empty")


def test_label_without_model_name() -> None:
    client = FakeClient(settings=FakeSettings(model=None))
    assert LLMProposer(client).label == "LLM"
