"""Proposers answer prompts with objective code: an LLM, the offline proposer, recorded answers."""

from modevolve.proposers.base import ParentInfo, Proposal, ProposalRequest, Proposer
from modevolve.proposers.components import COMPONENTS, Component, Term, read_terms, render_code
from modevolve.proposers.llm import LLMProposer
from modevolve.proposers.offline import OFFLINE_LABEL, OfflineProposer
from modevolve.proposers.replay import RecordedProposer, ReplayError, load_recorded

__all__ = [
    "COMPONENTS",
    "OFFLINE_LABEL",
    "Component",
    "LLMProposer",
    "OfflineProposer",
    "ParentInfo",
    "Proposal",
    "ProposalRequest",
    "Proposer",
    "RecordedProposer",
    "ReplayError",
    "Term",
    "load_recorded",
    "read_terms",
    "render_code",
]
