"""The prompt that asks an LLM for a repositioning objective (`evolve --reposition evolved`,
issue 24): P_sys, P_geo, the repositioning model (generated from the allow-list's
`REPOSITION_MEMBERS`, as P_model is from `SELF_MEMBERS`), the parent's repositioning objective
when one is refined, and the answer format. The assignment prompts are not touched: with
repositioning off nothing here is used.
"""

from __future__ import annotations

from modevolve.objective_code import allowlist as al
from modevolve.prompts import blocks as b
from modevolve.prompts.compose import Prompt
from modevolve.sim.state import PlanningState

REPOSITION_MARKER = "[P_reposition]"
REPOSITION_SEED = """def reposition_cost(self, i, j):
    return self.distMatrix[i][j]  # empty travel time of the move (s)
"""


REPOSITION_SYSTEM = """## [P_sys] System architecture and role
You are the adaptive objective designer of a ride-hailing dispatch system. You do not move \
taxis yourself: you write the cost function of a transportation problem that decides where idle \
taxis drive empty, and an exact solver computes the moves. The system is judged by the mean \
passenger waiting time over the whole simulation: lower is better. Your code is checked and \
interpreted; it is not run as free Python."""


def reposition_block() -> str:
    """The repositioning model: what the function decides, what it reads, how it is solved."""
    members = "\n".join(f"- {m.meaning}" for m in al.shown(al.REPOSITION_MEMBERS))
    return f"""## {REPOSITION_MARKER} Repositioning idle taxis
Besides the assignment, at every decision step the dispatcher may send idle taxis (no passenger \
assigned) empty to other zones, towards the requests a forecast expects. Per zone it computes a \
target number of taxis; zones above their target send their idle surplus to zones below it by an \
exact transportation problem: minimise the sum over moves of cost(i, j) plus self.shortfall for \
each taxi of a target left uncovered. You design cost(i, j), the cost in seconds of moving one \
idle taxi from zone id i to zone id j, as the function

{REPOSITION_SEED}
(the travel time alone is the classic rebalancing LP). It is called for every zone i with a \
surplus and every zone j with a deficit, and may read only (zone ids as keys):
{members}
Return a finite number; a move costing more than self.shortfall is never made. Use only \
arithmetic, comparisons, if/else, and the builtins and math functions of the assignment \
objective; nothing can be imported and self.* is read-only."""


def reposition_parent_block(code: str) -> str:
    """The parent's repositioning objective, to be improved."""
    return f"""## [Parent] The parent's repositioning objective
This repositioning objective belongs to an elite individual. Improve it: keep what sends taxis \
where requests appear, change what drives taxis empty for nothing.
```python
{code.rstrip()}
```"""


def reposition_format_block() -> str:
    return """## [Format] Answer format
Answer with one paragraph on the idea, then the complete function \
def reposition_cost(self, i, j) in one ```python block. Define no other function."""


def build_reposition_prompt(state: PlanningState, parent_code: str | None = None) -> Prompt:
    """The messages asking for a repositioning objective (W2 when `parent_code` is given)."""
    parts = [("geo", b.geo_block(state)), ("reposition", reposition_block())]
    if parent_code is not None:
        parts.append(("parent", reposition_parent_block(parent_code)))
    parts.append(("format", reposition_format_block()))
    system = REPOSITION_SYSTEM
    messages = [
        {"role": "system", "content": system},
        {"role": "user", "content": "\n\n".join(text for _, text in parts)},
    ]
    operator = "W1" if parent_code is None else "W2"
    names = ("sys", *(name for name, _ in parts))
    texts = (system, *(text for _, text in parts))
    return Prompt(messages, names, operator, "sys+geo+reposition", texts)
