"""The paper's LLM-only baselines: FunSearch- and EoH-style searches over priority functions.

An LLM (or the offline proposer, no LLM) writes `def priority(self, v, p):` scoring a
(taxi, passenger) pair, lower is better; the untrusted text is checked and interpreted by
`modevolve.objective_code` (never executed); `PriorityPlanner` matches greedily by score, no
optimiser. `run_search("funsearch" | "eoh", scenario, ...)` searches on the scenario and returns
the `SearchResult` (its `planner()` is the best program's planner). A search is one
`SearchMethod` object; `register_search` adds one (docs/howto.md). `run_set_search` searches on
instance sets at a budget (docs/llm-search-sets.md); `save_policy` keeps what it returns.
"""

from modevolve.baselines.llm_search.eoh import EoH, EoHSettings, eoh, eoh_prompt
from modevolve.baselines.llm_search.factory import (
    make_search_proposer,
    register_search,
    run_search,
    run_set_search,
    searched,
)
from modevolve.baselines.llm_search.funsearch import (
    FunSearch,
    FunSearchSettings,
    ProgramsDatabase,
    best_shot_prompt,
    funsearch,
)
from modevolve.baselines.llm_search.offline import OfflineSearchProposer
from modevolve.baselines.llm_search.policy import PriorityPolicy, load_policy, save_policy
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
    SEARCHES,
    LLMSearchProposer,
    SampleRecord,
    SearchMethod,
    SearchProposer,
    SearchRequest,
    SearchResult,
    Shown,
    get_search,
)
from modevolve.baselines.llm_search.sets import SetEvaluator, SetSearchResult, SetTask
from modevolve.proposers.base import OFFLINE_LABEL

__all__ = [
    "OFFLINE_LABEL",
    "PRIORITY_ENTRY",
    "SEARCHES",
    "SEED_CODE",
    "EoH",
    "EoHSettings",
    "Evaluation",
    "FunSearch",
    "FunSearchSettings",
    "LLMSearchProposer",
    "MatchSettings",
    "OfflineSearchProposer",
    "PriorityPlanner",
    "PriorityPolicy",
    "PriorityProgram",
    "ProgramsDatabase",
    "SampleRecord",
    "SearchMethod",
    "SearchProposer",
    "SearchRequest",
    "SearchResult",
    "SetEvaluator",
    "SetSearchResult",
    "SetTask",
    "Shown",
    "best_shot_prompt",
    "check_priority",
    "eoh",
    "eoh_prompt",
    "evaluate",
    "funsearch",
    "get_search",
    "load_policy",
    "make_search_proposer",
    "match",
    "parse_priority",
    "parse_priority_code",
    "register_search",
    "run_search",
    "run_set_search",
    "save_policy",
    "searched",
]
