"""Compose the blocks into the chat messages of one decision step (system + user).

The system message is P_sys. The user message holds, in order: P_geo, P_data or P_model,
P_restriction (when the composition has it), the rounds note (level 1 in rounds only), P_dyn,
the parent (W2/W3), the checker's feedback (when the previous answer failed), the operator block
and the answer format.
"""

from __future__ import annotations

from dataclasses import dataclass

from modevolve.prompts import blocks as b
from modevolve.prompts.blocks import Feedback, ParentInfo, estimate_tokens
from modevolve.sim.state import PlanningState

#: Composition name -> its scenario blocks (the paper's ablation of P_sce and P_restriction).
COMPOSITIONS: dict[str, tuple[str, ...]] = {
    "sys+geo+data": ("sys", "geo", "data"),
    "sys+geo+model": ("sys", "geo", "model"),
    "sys+geo+model+restriction": ("sys", "geo", "model", "restriction"),
}
DEFAULT_COMPOSITION = "sys+geo+model+restriction"
#: The operators: W1 random inference, W2 heuristic improvement, W3 innovative generation.
OPERATORS: tuple[str, ...] = ("W1", "W2", "W3")


@dataclass(frozen=True, eq=False)
class Prompt:
    """The messages sent for one step, the names of their blocks in order, operator, composition."""

    messages: list[dict[str, str]]
    blocks: tuple[str, ...]
    operator: str
    composition: str
    #: The text of each block, in the order of `blocks`.
    texts: tuple[str, ...] = ()

    @property
    def system(self) -> str:
        return self.messages[0]["content"]

    @property
    def user(self) -> str:
        return self.messages[1]["content"]

    def token_estimates(self) -> dict[str, int]:
        """Block name -> its estimated tokens (`estimate_tokens`: no tokenizer, ~4 characters
        per token)."""
        if len(self.texts) != len(self.blocks):
            raise ValueError("this Prompt has no per-block texts; build it with build_prompt()")
        return {name: estimate_tokens(t) for name, t in zip(self.blocks, self.texts, strict=True)}

    def text(self) -> str:
        """Both messages as one readable text (for display and snapshots)."""
        return "\n\n".join(f"=== {m['role']} ===\n{m['content']}" for m in self.messages) + "\n"


def build_prompt(
    state: PlanningState,
    *,
    composition: str = DEFAULT_COMPOSITION,
    operator: str = "W1",
    parent: ParentInfo | None = None,
    feedback: str | Feedback | None = None,
    level1_mode: str = "batch",
) -> Prompt:
    """The prompt of decision step `state.step` for `operator` under `composition`.

    Under `level1_mode="rounds"` (`dispatch.rounds`, the `best` preset) the user message says
    how the objective is then solved (the `rounds` block, before P_dyn).

    W2 and W3 need a `parent`; W1 never shows one (a parent passed with W1 is ignored).
    `feedback` is the checker's verdict on the previous step's answer when it was refused (a
    `Feedback` quotes the refused line; a plain message is shown as it is).
    """
    if composition not in COMPOSITIONS:
        raise ValueError(f"unknown composition {composition!r}; choose one of {list(COMPOSITIONS)}")
    if operator not in OPERATORS:
        raise ValueError(f"unknown operator {operator!r}; choose one of {list(OPERATORS)}")
    if operator != "W1" and parent is None:
        raise ValueError(f"operator {operator} refines a parent: pass parent=ParentInfo(...)")
    scenario = COMPOSITIONS[composition]
    parts: list[tuple[str, str]] = []
    for name in scenario[1:]:
        if name == "geo":
            parts.append((name, b.geo_block(state)))
        elif name == "data":
            parts.append((name, b.data_block()))
        elif name == "model":
            parts.append((name, b.model_block()))
        elif name == "restriction":
            parts.append((name, b.restriction_block()))
    if level1_mode == "rounds":
        parts.append(("rounds", b.rounds_block()))
    parts.append(("dyn", b.dyn_block(state)))
    if operator != "W1" and parent is not None:
        parts.append(("parent", b.parent_block(parent)))
    message = feedback.message if isinstance(feedback, Feedback) else feedback
    if feedback is not None and message is not None and message.strip():
        parts.append(("feedback", b.feedback_block(feedback)))
    parts.append((operator, b.operator_block(operator)))
    parts.append(("format", b.format_block()))
    system = b.sys_block()
    messages = [
        {"role": "system", "content": system},
        {"role": "user", "content": "\n\n".join(text for _, text in parts)},
    ]
    names = ("sys", *(name for name, _ in parts))
    texts = (system, *(text for _, text in parts))
    return Prompt(messages, names, operator, composition, texts)
