"""The prompt blocks of the paper (P_sys, P_geo, P_data, P_model, P_restriction, P_dyn, W1/W2/W3)
and their composition into the chat messages of one decision step."""

from modevolve.prompts.blocks import (
    BLOCK_MARKERS,
    DEFAULT_OBJECTIVE_CODE,
    DEFAULT_OBJECTIVE_DESCRIPTION,
    PARENT_TOKEN_BUDGET,
    TOKEN_ESTIMATE_LABEL,
    Feedback,
    ParentInfo,
    ParentStep,
    estimate_tokens,
)
from modevolve.prompts.compose import (
    COMPOSITIONS,
    DEFAULT_COMPOSITION,
    OPERATORS,
    Prompt,
    build_prompt,
)
from modevolve.prompts.state import state_at_step

__all__ = [
    "BLOCK_MARKERS",
    "COMPOSITIONS",
    "DEFAULT_COMPOSITION",
    "DEFAULT_OBJECTIVE_CODE",
    "DEFAULT_OBJECTIVE_DESCRIPTION",
    "OPERATORS",
    "PARENT_TOKEN_BUDGET",
    "TOKEN_ESTIMATE_LABEL",
    "Feedback",
    "ParentInfo",
    "ParentStep",
    "Prompt",
    "build_prompt",
    "estimate_tokens",
    "state_at_step",
]
