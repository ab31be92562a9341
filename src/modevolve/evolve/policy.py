"""What an evolution returns: a policy, the best individual's genes re-applied to any instance.

An individual is its harmony plan (per decision step the operator W1/W2/W3 and the parent it
improves) and its parents' objectives (what W2/W3 show the proposer). Applied to a new instance
(`apply_policy`), each step builds the prompt of that step's operator from the *new* instance's
live state and asks the same proposer with the same query seeds as in training, then checks,
compiles and solves the answer as the evaluation did (`evolve.evaluate.StepPlanner`). With the
offline proposer this is free and deterministic (applied to a training instance it gives the
training score again); with an LLM every query is a call at dispatch time, counted in
`PolicyRun.llm_calls` (answers already asked come back from the run's reply cache).

`best/policy.json` holds the plan and the slim parents; the settings and proposer come from the
run's `config.json`. `best/steps/` stays the exact replay of the training instance.
docs/policies.md says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modevolve.atomic import write_json_atomic
from modevolve.errors import DataError, ModevolveError
from modevolve.evolve.evaluate import Task, step_planner
from modevolve.evolve.harmony import StepPlan
from modevolve.evolve.individual import Individual, count_llm_calls
from modevolve.evolve.rundir import RunDir
from modevolve.evolve.settings import EvolveSettings
from modevolve.proposers import OFFLINE_LABEL, ObjectiveProposer
from modevolve.reposition import RepositioningPlanner, forecast_for
from modevolve.reposition.planner import policy_for
from modevolve.scenarios import Scenario
from modevolve.sim import Planner, SimResult, simulate
from modevolve.userfiles import read_json

POLICY_FORMAT = 1


def task_to_dict(task: Task) -> dict[str, Any]:
    return {
        "format": POLICY_FORMAT,
        "individual": task.individual,
        "generation": task.generation,
        "plan": [[p.operator, p.parent] for p in task.plan],
        "parents": {str(k): p.to_dict() for k, p in sorted(task.parents.items())},
    }


def task_from_dict(doc: Any, where: str) -> Task:
    """The `Task` of a policy file (a `DataError` naming `where` when it is not one)."""
    try:
        if doc.get("format") != POLICY_FORMAT:
            raise ValueError(f"format {doc.get('format')!r}, expected {POLICY_FORMAT}")
        plan = tuple(StepPlan(str(op), None if p is None else int(p)) for op, p in doc["plan"])
        parents = {int(k): Individual.from_dict(v) for k, v in doc["parents"].items()}
        return Task(int(doc["individual"]), int(doc["generation"]), plan, parents)
    except (AttributeError, KeyError, TypeError, ValueError) as e:
        raise DataError(f"{where}: not a policy ({type(e).__name__}: {e})") from None


def write_policy(rd: RunDir, task: Task) -> Path:
    path = rd.best_policy_file
    write_json_atomic(path, task_to_dict(task))
    return path


@dataclass(frozen=True)
class Policy:
    """A run's policy: the best individual's task, the run's settings and proposer label."""

    task: Task
    settings: EvolveSettings
    proposer: str
    city: str
    origin: str

    @property
    def offline(self) -> bool:
        return self.proposer == OFFLINE_LABEL


def is_run_dir(path: str | Path) -> bool:
    """`path` is an evolution's run directory (its `config.json` is there)."""
    return RunDir(Path(path)).has_config()


def read_policy(run_dir: str | Path) -> Policy:
    """The policy of the run in `run_dir` (a ModevolveError when it has none)."""
    rd = RunDir(Path(run_dir))
    file = rd.best_policy_file
    if not file.is_file():
        raise ModevolveError(
            f"{run_dir}: no {RunDir.best_policy_file} (a run still going, or made before "
            f"policies); replay its best steps exactly with --objective {rd.best_steps_dir}"
        )
    task = task_from_dict(read_json(file), str(file))
    config = rd.read_config()
    try:
        settings = EvolveSettings(**config["settings"])
    except ValueError as e:
        raise DataError(f"{rd.config_file}: settings unreadable ({e})") from None
    city = str(config["scenario"].get("city", ""))
    return Policy(task, settings, config["proposer"], city, str(file))


@dataclass(frozen=True)
class PolicyRun:
    """A policy applied to one instance: the simulation and what its queries cost."""

    result: SimResult
    queries: int
    llm_calls: int
    tokens: int
    errors: int


def apply_policy(
    policy: Policy | Task,
    scenario: Scenario,
    proposer: ObjectiveProposer,
    settings: EvolveSettings | None = None,
    tie_seed: int | None = None,
    reposition: str | Path | None = None,
) -> PolicyRun:
    """Simulate `scenario` with the policy re-queried at each step (see the module docstring).
    `reposition`: the run's evolved repositioning objective (`best/reposition.py` of an
    `evolve --reposition evolved` run; one gene for the whole run, so it applies unchanged), or
    a policy name of `reposition.planner.policy_for` (`lp`, `lookahead`)."""
    if isinstance(policy, Policy):
        task, settings = policy.task, policy.settings
    else:
        task = policy
    if settings is None:
        raise ValueError("apply_policy: a task needs its settings")
    planner = step_planner(task, proposer, settings, scenario, tie_seed)
    outer: Planner = planner
    if reposition is not None:
        outer = RepositioningPlanner(planner, policy_for(str(reposition)), forecast_for(scenario))
    result = simulate(scenario, outer, settings.semantics, settings.interval)
    steps = tuple(planner.records[k] for k in sorted(planner.records))
    return PolicyRun(
        result,
        queries=sum(s.queried for s in steps),
        llm_calls=count_llm_calls(steps, OFFLINE_LABEL),
        tokens=sum(s.prompt_tokens + s.completion_tokens for s in steps),
        errors=sum(s.queried and not s.ok for s in steps),
    )


__all__ = [
    "Policy",
    "PolicyRun",
    "apply_policy",
    "is_run_dir",
    "read_policy",
    "task_from_dict",
    "task_to_dict",
    "write_policy",
]
