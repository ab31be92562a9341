"""Proposers answer prompts: an LLM, the offline proposers, recorded answers.

`base.Proposer[R]` is the one protocol of every search (objective code for the hybrid,
priority functions for FunSearch/EoH); `llm.LLMAdapter` the one LLM adapter; `components` the
one template class (`Component`, `Term`) of both offline proposers.
"""

from modevolve.proposers.base import (
    OFFLINE_LABEL,
    Concurrency,
    LibraryProposer,
    ObjectiveProposer,
    ParentInfo,
    Proposal,
    ProposalRequest,
    Proposer,
    Request,
    concurrency_of,
)
from modevolve.proposers.components import COMPONENTS, Component, Term, read_terms, render_code
from modevolve.proposers.llm import LLMAdapter, LLMProposer
from modevolve.proposers.offline import OfflineProposer
from modevolve.proposers.replay import RecordedProposer, ReplayError, load_recorded

__all__ = [
    "COMPONENTS",
    "OFFLINE_LABEL",
    "Component",
    "Concurrency",
    "LLMAdapter",
    "LLMProposer",
    "LibraryProposer",
    "ObjectiveProposer",
    "OfflineProposer",
    "ParentInfo",
    "Proposal",
    "ProposalRequest",
    "Proposer",
    "RecordedProposer",
    "ReplayError",
    "Request",
    "Term",
    "concurrency_of",
    "load_recorded",
    "read_terms",
    "render_code",
]
