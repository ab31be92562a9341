"""Baselines of the paper's tables and references: Full RL (Xu et al. 2018), Default + RL-Seq
(Nazari et al. 2018; needs the `rl` extra), FunSearch and EoH (LLM-only priority-function search),
batch insertion, the clairvoyant reference and a lower bound on the mean wait."""

from modevolve.baselines.clairvoyant import (
    ClairvoyantPlanner,
    ClairvoyantSettings,
    clairvoyant_plan,
    simulate_clairvoyant,
    wait_lower_bound,
    wait_lower_bound_s,
)
from modevolve.baselines.full_rl import FullRLPlanner, FullRLSettings, ValueTable, train_full_rl
from modevolve.baselines.insertion import InsertionPlanner, InsertionSettings
from modevolve.baselines.llm_search import (
    EoHSettings,
    FunSearchSettings,
    PriorityPlanner,
    run_search,
)
from modevolve.baselines.rl_seq import RLSeqPlanner, RLSeqSettings, SeqPolicy, train_rl_seq

__all__ = [
    "ClairvoyantPlanner",
    "ClairvoyantSettings",
    "EoHSettings",
    "FullRLPlanner",
    "FullRLSettings",
    "FunSearchSettings",
    "InsertionPlanner",
    "InsertionSettings",
    "PriorityPlanner",
    "RLSeqPlanner",
    "RLSeqSettings",
    "SeqPolicy",
    "ValueTable",
    "clairvoyant_plan",
    "run_search",
    "simulate_clairvoyant",
    "train_full_rl",
    "train_rl_seq",
    "wait_lower_bound",
    "wait_lower_bound_s",
]
