"""What FunSearch and EoH return, as a policy saved to a folder: the priority function.

A priority function is step-independent: the same function scores every (taxi, passenger) pair
of every step of any instance, so applying it elsewhere costs no LLM call. `simulate --method
funsearch|eoh --save-policy DIR` writes `DIR/priority-policy.json` (the code, the idea, the
semantics, step and matching rule it was searched with, where and on which instance sets, and
its scores) and `DIR/priority.py` (the code, for people); `simulate --objective DIR --scenario S
--scenario-seed N` applies it to any instance (`is_priority_policy` tells such a folder from an
evolution's run directory). The code is untrusted text: it is checked again when loaded.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from modevolve.atomic import write_text_atomic
from modevolve.baselines.llm_search.priority import (
    MatchSettings,
    PriorityPlanner,
    PriorityProgram,
    parse_priority_code,
)
from modevolve.errors import ModevolveError
from modevolve.objective_code import ObjectiveCodeError
from modevolve.provenance import provenance
from modevolve.sim import Semantics, is_semantics

#: The policy file of a saved priority function (its presence marks the folder).
POLICY_FILE = "priority-policy.json"
CODE_FILE = "priority.py"
KIND = "priority-function"


@dataclass(frozen=True)
class PriorityPolicy:
    """A saved priority function and how it was searched: `semantics`, decision `interval` (s)
    and matching `rule` (the defaults of a later simulation), `city` and `shape` (the defaults of
    its scenario), and `origin`: the method, proposer, seed, instance sets and scores."""

    code: str
    thought: str
    semantics: Semantics
    interval: int
    rule: str
    city: str
    shape: str
    method: str
    origin: dict[str, Any] = field(default_factory=dict)

    def program(self) -> PriorityProgram:
        """The checked program (ModevolveError with the checker's verdict when refused)."""
        try:
            return parse_priority_code(self.code, self.thought)
        except ObjectiveCodeError as e:
            raise ModevolveError(f"the saved priority function is refused: {e}") from None

    def planner(self) -> PriorityPlanner:
        return PriorityPlanner(self.program(), MatchSettings(rule=self.rule), name=self.method)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": KIND, **asdict(self), "provenance": provenance()}


def is_priority_policy(path: str | Path) -> bool:
    """`path` is a folder holding a saved priority function (`POLICY_FILE`)."""
    return (Path(path) / POLICY_FILE).is_file()


def save_policy(folder: str | Path, policy: PriorityPolicy) -> Path:
    """Write `POLICY_FILE` and `CODE_FILE` into `folder` (created); returns the policy file."""
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    write_text_atomic(root / CODE_FILE, policy.code.rstrip("\n") + "\n")
    path = root / POLICY_FILE
    write_text_atomic(path, json.dumps(policy.to_dict(), indent=1, default=str) + "\n")
    return path


def load_policy(folder: str | Path) -> PriorityPolicy:
    """The policy saved in `folder`; ModevolveError naming the file when it cannot be used."""
    path = Path(folder) / POLICY_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ModevolveError(f"{path}: cannot read the saved priority function ({e})") from None
    if not isinstance(doc, dict) or doc.get("kind") != KIND:
        raise ModevolveError(f"{path}: not a saved priority function (kind {KIND!r})")
    try:
        semantics = str(doc["semantics"])
        if not is_semantics(semantics):
            raise ModevolveError(f"{path}: semantics must be paper or online, got {semantics!r}")
        policy = PriorityPolicy(
            code=str(doc["code"]),
            thought=str(doc.get("thought", "")),
            semantics=semantics,
            interval=int(doc["interval"]),
            rule=str(doc.get("rule", "best-pair")),
            city=str(doc["city"]),
            shape=str(doc["shape"]),
            method=str(doc.get("method", "priority")),
            origin=dict(doc.get("origin") or {}),
        )
        MatchSettings(rule=policy.rule)
    except (KeyError, TypeError, ValueError) as e:
        raise ModevolveError(f"{path}: a saved priority function lacks or mangles {e}") from None
    return policy
