"""One evaluation: a simulation run of one individual (Alg. "LLM-Optimizer Interaction Protocol").

At each decision step the individual's operator for that step builds the prompt (scenario blocks,
live state, parent objective and fitness for W2/W3, the previous step's verdict as feedback), the
proposer answers, the answer is checked and compiled into level 1; a refused or failed answer
falls back to the default objective and the verdict is recorded. Open loop queries once (the first
decision) and reuses that objective; in `online` semantics the objective is refreshed every
`query_interval` seconds. The fitness is the run's total passenger wait in seconds.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.presets import ROUNDS_MODEL_NOTE, get_preset
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import ModevolveError
from modevolve.evolve.harmony import StepPlan
from modevolve.evolve.individual import Individual, StepRecord
from modevolve.evolve.settings import EvolveSettings
from modevolve.llm import LLMBudgetExceeded, LLMCacheMiss, LLMEndpointDown
from modevolve.objective_code import (
    BuiltObjective,
    ObjectiveCodeError,
    extract_answer,
    parse_answer,
)
from modevolve.prompts import (
    DEFAULT_OBJECTIVE_CODE,
    Feedback,
    ParentInfo,
    ParentStep,
    Prompt,
    build_prompt,
)
from modevolve.proposers import ProposalRequest, Proposer, ReplayError
from modevolve.scenarios import Scenario
from modevolve.sim import PlanningState, simulate


def query_seed(seed: int, individual: int, step: int) -> int:
    """The proposer's seed for one query, independent of execution order."""
    return int(np.random.SeedSequence([seed, individual, step]).generate_state(1)[0])


@dataclass(frozen=True)
class Task:
    """Everything a worker needs to evaluate one individual (picklable for process pools)."""

    individual: int
    generation: int
    plan: tuple[StepPlan, ...]
    parents: Mapping[int, Individual]  # slim parents by id (TokenSelect)


class _StepObjectives:
    """The per-step objective source handed to the dispatcher; records every step."""

    def __init__(
        self,
        task: Task,
        proposer: Proposer,
        settings: EvolveSettings,
        n_passengers: int | None = None,
    ) -> None:
        self.task = task
        self.proposer = proposer
        self.settings = settings
        self.n_passengers = n_passengers
        self.records: dict[int, StepRecord] = {}
        self.current: tuple[CodeObjective | None, StepRecord] | None = None
        self.last_query_time: int | None = None
        self.feedback: Feedback | None = None

    def _due(self, state: PlanningState) -> bool:
        if self.current is None:
            return True
        if self.settings.loop == "open":
            return False
        if state.semantics == "online" and self.last_query_time is not None:
            return state.time - self.last_query_time >= self.settings.query_interval
        return True

    def __call__(self, state: PlanningState, problem: AssignmentProblem):
        plan = self.task.plan[min(state.step, len(self.task.plan) - 1)]
        if self._due(state):
            self.current = self._query(state, plan)
            self.last_query_time = state.time
            objective, record = self.current
        else:
            assert self.current is not None
            objective, prev = self.current
            record = replace(
                prev, step=state.step, time=state.time, queried=False, messages=(), answer=""
            )
        self.records[state.step] = record
        if objective is None:
            return manual_objective("default")
        return CodeObjective(objective.program, "llm", self._on_build(state.step))

    def _on_build(self, step: int):
        def hook(built: BuiltObjective | None, error: ObjectiveCodeError | None) -> None:
            rec = self.records[step]
            if error is not None:
                v = error.verdict
                self.records[step] = replace(
                    rec, ok=False, error_kind=v.error_kind, message=v.message_llm, fallback=True
                )
                self.feedback = Feedback(v.message_llm, v.line, rec.objective_code)
            else:
                self.records[step] = replace(rec, ok=True, fallback=False)
                self.feedback = None

        return hook

    def _query(
        self, state: PlanningState, plan: StepPlan
    ) -> tuple[CodeObjective | None, StepRecord]:
        parent_info = None
        if plan.operator != "W1" and plan.parent is not None:
            parent = self.task.parents[plan.parent]
            used = parent.objective_at(state.step)
            code, desc = used or (DEFAULT_OBJECTIVE_CODE, "the default objective (fallback)")
            parent_info = ParentInfo(
                code,
                parent.fitness,
                desc,
                n_passengers=self.n_passengers,
                mean_wait_min=parent.mean_wait_min,
                steps=_parent_steps(parent),
            )
        operator = plan.operator if parent_info is not None else "W1"
        prompt = build_prompt(
            state,
            composition=self.settings.composition,
            operator=operator,
            parent=parent_info,
            feedback=self.feedback,
        )
        if get_preset(self.settings.preset).level1_mode == "rounds":
            prompt = _with_rounds_note(prompt)
        req = ProposalRequest(
            prompt=prompt,
            state=state,
            operator=operator,
            parent=parent_info,
            individual=self.task.individual,
            step=state.step,
            sample=self.task.individual,  # each individual's query is its own draw
            rng_seed=query_seed(self.settings.seed, self.task.individual, state.step),
        )
        proposal = self.proposer.propose(req)
        base = StepRecord(
            step=state.step,
            time=state.time,
            operator=operator,
            parent=plan.parent if parent_info is not None else None,
            queried=True,
            prompt_blocks=prompt.blocks,
            messages=tuple(prompt.messages),
            answer=proposal.text,
            proposer=proposal.proposer,
            prompt_tokens=proposal.prompt_tokens,
            completion_tokens=proposal.completion_tokens,
            latency_s=proposal.latency_s,
            cached=proposal.cached,
        )
        if proposal.error:
            msg = f"no answer: {proposal.error}"
            self.feedback = None
            return None, replace(base, error_kind="llm", message=msg)
        try:
            program = parse_answer(proposal.text)
        except ObjectiveCodeError as e:
            v = e.verdict
            self.feedback = Feedback(v.message_llm, v.line, _extracted_code(proposal.text))
            return None, replace(base, error_kind=v.error_kind, message=v.message_llm)
        rec = replace(base, objective_code=program.code, description=program.description)
        return CodeObjective(program, "llm"), rec


def _with_rounds_note(prompt: Prompt) -> Prompt:
    """The prompt with the rounds addendum of the model block (`presets.ROUNDS_MODEL_NOTE`),
    placed before the dynamic state block."""
    names, texts = list(prompt.blocks), list(prompt.texts)
    at = names.index("dyn") if "dyn" in names else len(names)
    names.insert(at, "rounds")
    texts.insert(at, ROUNDS_MODEL_NOTE)
    messages = [dict(m) for m in prompt.messages]
    messages[1]["content"] = "\n\n".join(texts[1:])
    return replace(prompt, messages=messages, blocks=tuple(names), texts=tuple(texts))


def _parent_steps(parent: Individual) -> tuple[ParentStep, ...]:
    """The parent's objective and verdict at every step it queried (shown in the parent block)."""
    return tuple(
        ParentStep(s.step, s.time, s.ok, s.objective_code, s.description, s.message)
        for s in parent.steps
        if s.queried
    )


def _extracted_code(text: str) -> str | None:
    """The code the checker saw in `text` (its line numbers are the verdict's), if any."""
    try:
        return extract_answer(text).code
    except ObjectiveCodeError:
        return None


def evaluate(
    scenario: Scenario, task: Task, proposer: Proposer, settings: EvolveSettings
) -> Individual:
    """Simulate one individual; a run that breaks has no fitness (it ranks last, never first)."""
    t0 = time.perf_counter()
    preset = get_preset(settings.preset)
    if preset.name != "paper" and hasattr(proposer, "with_library"):
        proposer = proposer.with_library(preset.library)  # the offline proposer's library
    steps = _StepObjectives(task, proposer, settings, n_passengers=len(scenario.requests))
    dispatcher = TwoLevelDispatcher(
        steps, name=f"evolved#{task.individual}", level1_mode=preset.level1_mode
    )
    try:
        result = simulate(scenario, dispatcher, settings.semantics, settings.interval)
    except (LLMBudgetExceeded, LLMCacheMiss, LLMEndpointDown, ReplayError):
        raise  # the run stops cleanly; resume continues from the last finished individual
    except ModevolveError as e:
        return Individual(
            task.individual,
            task.generation,
            None,
            None,
            tuple(steps.records[k] for k in sorted(steps.records)),
            error=f"{type(e).__name__}: {e}",
            wall_s=time.perf_counter() - t0,
        )
    waits = tuple(int(r.wait) for r in result.records)
    return Individual(
        id=task.individual,
        generation=task.generation,
        fitness=float(result.total_wait_s),
        mean_wait_min=result.mean_wait_min,
        steps=tuple(steps.records[k] for k in sorted(steps.records)),
        wall_s=time.perf_counter() - t0,
        waits=waits,
    )
