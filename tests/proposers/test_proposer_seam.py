"""One seam for both stacks: one protocol, one LLM adapter, one label, one template class."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from modevolve.baselines import llm_search
from modevolve.baselines.llm_search import LLMSearchProposer, OfflineSearchProposer, SearchRequest
from modevolve.baselines.llm_search import offline as search_offline
from modevolve.llm import LLMEndpointDown
from modevolve.proposers import (
    OFFLINE_LABEL,
    Component,
    LibraryProposer,
    LLMAdapter,
    LLMProposer,
    OfflineProposer,
    ProposalRequest,
    Proposer,
    RecordedProposer,
    Request,
    Term,
    concurrency_of,
)

MakeRequest = Callable[..., ProposalRequest]


@dataclass
class Down:
    """A client whose endpoint is down."""

    def complete(self, messages: list[dict[str, Any]], *, sample: int = 0) -> Any:
        raise LLMEndpointDown("down")


def _proposers(tmp_path: Path) -> dict[str, Proposer[Any]]:
    (tmp_path / "a.txt").write_text("x")
    return {
        "llm": LLMProposer(Down()),
        "offline": OfflineProposer(0),
        "replay": RecordedProposer(tmp_path),
        "search-llm": LLMSearchProposer(Down()),
        "search-offline": OfflineSearchProposer(0),
    }


def test_every_proposer_declares_how_it_runs(tmp_path: Path) -> None:
    kinds = {k: p.concurrency for k, p in _proposers(tmp_path).items()}
    assert kinds == {
        "llm": "thread",
        "offline": "process",
        "replay": "thread",
        "search-llm": "thread",
        "search-offline": "process",
    }
    assert all(isinstance(p, Proposer) for p in _proposers(tmp_path).values())


def test_concurrency_of_defaults_to_threads() -> None:
    class Mine:
        label = "offline proposer (no LLM), my own"  # the label no longer decides

    assert concurrency_of(Mine()) == "thread"
    assert concurrency_of(OfflineProposer(0)) == "process"


def test_one_label_one_adapter_one_template_class() -> None:
    assert llm_search.OFFLINE_LABEL is OFFLINE_LABEL
    assert OfflineSearchProposer(0).label == OfflineProposer(0).label == OFFLINE_LABEL
    assert issubclass(LLMSearchProposer, LLMAdapter) and issubclass(LLMProposer, LLMAdapter)
    assert all(type(p) is Component for p in search_offline.PARTS)
    assert issubclass(search_offline.Term, Term)
    assert search_offline.Term("reach", 1.0).component is search_offline.BY_NAME["reach"]
    assert Term("pickup_distance", 1.0).component.group == "time"


def test_requests_share_what_the_adapter_reads(make_request: MakeRequest) -> None:
    req = make_request(individual=2, step=1, sample=4)
    search = SearchRequest([{"role": "user", "content": "q"}], "eoh", "I1", (), sample=7)
    assert isinstance(req, Request) and isinstance(search, Request)
    assert req.messages == req.prompt.messages and req.where == "individual 2, step 1"
    assert search.where == "eoh I1 #7"


def test_endpoint_down_stops_the_hybrid_but_not_a_search(make_request: MakeRequest) -> None:
    with pytest.raises(LLMEndpointDown):
        LLMProposer(Down()).propose(make_request())
    search = SearchRequest([], "funsearch", "best-shot", (), sample=0)
    answer = LLMSearchProposer(Down()).propose(search)
    assert not answer.ok and "down" in (answer.error or "")


def test_library_capability() -> None:
    assert isinstance(OfflineProposer(0), LibraryProposer)
    assert OfflineProposer(3).with_library("best").library == "best"
    assert not isinstance(LLMProposer(Down()), LibraryProposer)
    assert not isinstance(OfflineSearchProposer(0), LibraryProposer)
