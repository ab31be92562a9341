"""The paper's LLM-only baselines: FunSearch- and EoH-style searches over priority functions.

An LLM (or the offline proposer, no LLM) writes `def priority(self, v, p):` scoring a
(taxi, passenger) pair, lower is better; the untrusted text is checked and interpreted by
`modevolve.objective_code` (never executed); `PriorityPlanner` matches greedily by score, no
optimiser. `make_search_planner("funsearch" | "eoh", scenario, ...)` searches on the scenario and
returns the best program's planner.
"""

from modevolve.baselines.llm_search.eoh import EoHSettings, eoh, eoh_prompt
from modevolve.baselines.llm_search.factory import (
    make_search_planner,
    make_search_proposer,
    run_search,
)
from modevolve.baselines.llm_search.funsearch import (
    FunSearchSettings,
    ProgramsDatabase,
    best_shot_prompt,
    funsearch,
)
from modevolve.baselines.llm_search.offline import OfflineSearchProposer
from modevolve.baselines.llm_search.priority import (
    PRIORITY_ENTRY,
    SEED_CODE,
    Evaluation,
    MatchSettings,
    PriorityPlanner,
    PriorityProgram,
    check_priority,
    evaluate,
    match,
    parse_priority,
    parse_priority_code,
)
from modevolve.baselines.llm_search.search import (
    LLMSearchProposer,
    SampleRecord,
    SearchProposer,
    SearchRequest,
    SearchResult,
    Shown,
)
from modevolve.proposers.base import OFFLINE_LABEL

__all__ = [
    "OFFLINE_LABEL",
    "PRIORITY_ENTRY",
    "SEED_CODE",
    "EoHSettings",
    "Evaluation",
    "FunSearchSettings",
    "LLMSearchProposer",
    "MatchSettings",
    "OfflineSearchProposer",
    "PriorityPlanner",
    "PriorityProgram",
    "ProgramsDatabase",
    "SampleRecord",
    "SearchProposer",
    "SearchRequest",
    "SearchResult",
    "Shown",
    "best_shot_prompt",
    "check_priority",
    "eoh",
    "eoh_prompt",
    "evaluate",
    "funsearch",
    "make_search_planner",
    "make_search_proposer",
    "match",
    "parse_priority",
    "parse_priority_code",
    "run_search",
]
