"""One evaluation: a simulation run of one individual, planned by its `StepPlanner` (Alg.
"LLM-Optimizer Interaction Protocol").

At each decision step `StepPlanner.plan` runs, in this order:

1. ask: when a query is due, the step's operator (W1/W2/W3 of the individual's harmony plan)
   builds the prompt (scenario blocks, live state, parent objective and fitness, the previous
   verdict as feedback) and the proposer answers (`Proposer[ProposalRequest]`);
2. check: the answer is extracted and checked into an objective program, or refused with a
   verdict (then the step uses the default objective);
3. compile: level 1 compiles the program on the step's problem (once per round in `rounds`
   mode); the outcome is kept as a value (`CompiledStep.error`);
4. solve: the two-level dispatcher solves level 1 (falling back to the default objective on a
   refused compile) and sequences level 2.

The step's `StepRecord` and the feedback for the next query are then derived from the decision
and the compile outcome (`settle`). Open loop queries once (the first decision) and reuses that
objective; in `online` semantics the objective is refreshed every `query_interval` seconds. The
fitness is the run's total passenger wait in seconds (the one fitness unit of every search;
minutes only in reports and on the console).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from modevolve.dispatch.assignment import AssignmentSettings, Objective, slot_solver
from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import ModevolveError, RunStopped
from modevolve.evolve.harmony import StepPlan
from modevolve.evolve.individual import (
    NO_ANSWER,
    Individual,
    InstanceScore,
    StepRecord,
    count_llm_calls,
)
from modevolve.evolve.reposition_gene import AskedGene, Gene
from modevolve.evolve.settings import EvolveSettings
from modevolve.instance_sets import TrainingInstance
from modevolve.objective_code import (
    ObjectiveCodeError,
    ObjectiveProgram,
    extract_answer,
    parse_answer,
)
from modevolve.objective_code.canonical import CanonicalObjective
from modevolve.prompts import (
    DEFAULT_OBJECTIVE_CODE,
    Feedback,
    ParentInfo,
    ParentStep,
    build_prompt,
)
from modevolve.proposers import (
    OFFLINE_LABEL,
    LibraryProposer,
    ObjectiveProposer,
    Proposal,
    ProposalRequest,
)
from modevolve.reposition import RepositioningPlanner, forecast_for
from modevolve.scenarios import Scenario
from modevolve.sim import Plan, Planner, PlanningState, simulate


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
    #: The individual's repositioning gene (`evolve --reposition evolved`), else None.
    reposition: Gene | None = None


@dataclass(frozen=True)
class Decision:
    """A step's checked answer: the `program` to compile (None: the default objective), the
    step's record so far and the feedback for the next query."""

    program: ObjectiveProgram | None
    record: StepRecord
    feedback: Feedback | None


class CompiledStep:
    """The level-1 objective of a step's program. The dispatcher compiles it once per round;
    each compile's outcome is kept in `outcomes` (None: it compiled; else the refusal)."""

    name = "llm"

    def __init__(self, program: ObjectiveProgram) -> None:
        self.code = CodeObjective(program, self.name)
        self.outcomes: list[ObjectiveCodeError | None] = []

    def canonical(self, problem: AssignmentProblem) -> CanonicalObjective:
        try:
            canon = self.code.canonical(problem)
        except ObjectiveCodeError as e:
            self.outcomes.append(e)
            raise
        self.outcomes.append(None)
        return canon


def settle(decision: Decision, compiled: CompiledStep | None) -> tuple[StepRecord, Feedback | None]:
    """The step's final record and the next query's feedback: the decision's, updated by each
    compile outcome in turn (the last one decides whether the step is ok; it fell back when no
    compile of it succeeded: in rounds some rounds may use the program and others the default,
    and `best/steps/` then keeps the program, whose replay falls back in the same rounds)."""
    rec, feedback = decision.record, decision.feedback
    used = False
    for error in compiled.outcomes if compiled is not None else ():
        if error is None:
            rec, feedback, used = replace(rec, ok=True, fallback=False), None, True
            continue
        v = error.verdict
        rec = replace(
            rec, ok=False, error_kind=v.error_kind, message=v.message_llm, fallback=not used
        )
        feedback = Feedback(v.message_llm, v.line, rec.objective_code)
    return rec, feedback


class StepPlanner:
    """The planner of one individual: ask -> check -> compile -> solve at every step (see the
    module docstring); `records` holds every step's record."""

    def __init__(
        self,
        task: Task,
        proposer: ObjectiveProposer,
        settings: EvolveSettings,
        n_passengers: int | None = None,
        *,
        name: str | None = None,
        level1_mode: str = "batch",
        tie_seed: int | None = None,
    ) -> None:
        self.task = task
        self.tie_seed = tie_seed
        self.proposer = proposer
        self.settings = settings
        self.n_passengers = n_passengers
        self.name = name or f"evolved#{task.individual}"
        self.level1_mode = level1_mode
        self.records: dict[int, StepRecord] = {}
        self.current: Decision | None = None
        self.last_query_time: int | None = None
        self.feedback: Feedback | None = None
        slot_solver()  # level 1's solver is imported now, not inside the first step's timing

    def plan(self, state: PlanningState) -> Plan:
        objective, compiled = self.objective(state)  # ask, check
        dispatcher = TwoLevelDispatcher(
            objective,
            assignment=AssignmentSettings(tie_seed=self.tie_seed),
            name=self.name,
            level1_mode=self.level1_mode,
        )
        plan = dispatcher.plan(state)  # compile, solve
        assert self.current is not None
        self.records[state.step], self.feedback = settle(self.current, compiled)
        return plan

    def objective(self, state: PlanningState) -> tuple[Objective, CompiledStep | None]:
        """The step's level-1 objective (asking the proposer when a query is due) and, for a
        program, the object that compiles it."""
        if self._due(state):
            decision = self.check(self.ask(state))
            if decision.program is not None:  # the compile outcome decides the next feedback
                decision = replace(decision, feedback=self.feedback)
            self.last_query_time = state.time
        else:
            assert self.current is not None
            prev = self.current.record
            record = replace(
                prev, step=state.step, time=state.time, queried=False, messages=(), answer=""
            )
            decision = replace(self.current, record=record, feedback=self.feedback)
        self.current = decision
        self.feedback = decision.feedback
        self.records[state.step] = decision.record
        if decision.program is None:
            return manual_objective("default"), None
        compiled = CompiledStep(decision.program)
        return compiled, compiled

    def _due(self, state: PlanningState) -> bool:
        if self.current is None:
            return True
        if self.settings.loop == "open":
            return False
        if state.semantics == "online" and self.last_query_time is not None:
            return state.time - self.last_query_time >= self.settings.query_interval
        return True

    def ask(self, state: PlanningState) -> tuple[ProposalRequest, Proposal, int | None]:
        """The step's request, the proposer's answer and the parent asked about (if any)."""
        plan = self.task.plan[min(state.step, len(self.task.plan) - 1)]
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
            level1_mode=self.settings.preset_spec.level1_mode,
        )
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
        return req, self.proposer.propose(req), plan.parent if parent_info is not None else None

    @staticmethod
    def check(asked: tuple[ProposalRequest, Proposal, int | None]) -> Decision:
        """The answer extracted and checked: a program, or the verdict that refused it."""
        req, proposal, parent = asked
        base = StepRecord(
            step=req.step,
            time=req.state.time,
            operator=req.operator,
            parent=parent,
            queried=True,
            prompt_blocks=req.prompt.blocks,
            messages=tuple(req.prompt.messages),
            answer=proposal.text,
            proposer=proposal.proposer,
            prompt_tokens=proposal.prompt_tokens,
            completion_tokens=proposal.completion_tokens,
            latency_s=proposal.latency_s,
            cached=proposal.cached,
        )
        if proposal.error:
            msg = f"no answer: {proposal.error}"
            return Decision(None, replace(base, error_kind=NO_ANSWER, message=msg), None)
        try:
            program = parse_answer(proposal.text)
        except ObjectiveCodeError as e:
            v = e.verdict
            feedback = Feedback(v.message_llm, v.line, _extracted_code(proposal.text))
            return Decision(
                None, replace(base, error_kind=v.error_kind, message=v.message_llm), feedback
            )
        rec = replace(base, objective_code=program.code, description=program.description)
        return Decision(program, rec, None)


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


def step_planner(
    task: Task,
    proposer: ObjectiveProposer,
    settings: EvolveSettings,
    scenario: Scenario,
    tie_seed: int | None = None,
) -> StepPlanner:
    """The planner of `task` on `scenario` with its preset's component library and level-1
    mode: an evaluation's, and a policy's on a new instance (`evolve.policy`)."""
    preset = settings.preset_spec
    if preset.name != "paper" and isinstance(proposer, LibraryProposer):
        proposer = proposer.with_library(preset.library)  # type: ignore[assignment]
    return StepPlanner(
        task,
        proposer,
        settings,
        n_passengers=len(scenario.requests),
        level1_mode=preset.level1_mode,
        tie_seed=tie_seed,
    )


def evaluate(
    scenario: Scenario,
    task: Task,
    proposer: ObjectiveProposer,
    settings: EvolveSettings,
    tie_seed: int | None = None,
) -> Individual:
    """Simulate one individual; a run that breaks has no fitness (it ranks last, never first)."""
    t0 = time.perf_counter()
    planner = step_planner(task, proposer, settings, scenario, tie_seed)
    asked = None
    outer: Planner = planner
    if task.reposition is not None:
        llm = None if isinstance(proposer, LibraryProposer) else proposer
        asked = AskedGene(task.reposition, llm, task.individual, settings.seed)
        outer = RepositioningPlanner(planner, asked, forecast_for(scenario))
    try:
        result = simulate(scenario, outer, settings.semantics, settings.interval)
    except RunStopped:
        raise  # the run stops cleanly; resume continues from the last finished individual
    except ModevolveError as e:
        return Individual(
            task.individual,
            task.generation,
            None,
            None,
            tuple(planner.records[k] for k in sorted(planner.records)),
            error=f"{type(e).__name__}: {e}",
            wall_s=time.perf_counter() - t0,
            reposition=None if asked is None else asked.code,
        )
    waits = tuple(int(r.wait) for r in result.records)
    return Individual(
        id=task.individual,
        generation=task.generation,
        fitness=float(result.total_wait_s),
        mean_wait_min=result.mean_wait_min,
        steps=tuple(planner.records[k] for k in sorted(planner.records)),
        wall_s=time.perf_counter() - t0,
        waits=waits,
        reposition=None if asked is None else asked.code,
    )


def evaluate_instance(
    scenario: Scenario,
    instance: TrainingInstance,
    task: Task,
    proposer: ObjectiveProposer,
    settings: EvolveSettings,
) -> Individual:
    """Simulate one individual on one instance of a set with its tie seed; the individual
    carries that instance's score (`merge_runs` combines several)."""
    ind = evaluate(scenario, task, proposer, settings, instance.tie_seed)
    score = InstanceScore(
        instance.scenario_seed,
        ind.fitness,
        ind.mean_wait_min,
        queries=sum(s.queried for s in ind.steps),
        llm_calls=count_llm_calls(ind.steps, OFFLINE_LABEL),
        tokens=sum(s.prompt_tokens + s.completion_tokens for s in ind.steps),
        errors=sum(s.queried and not s.ok for s in ind.steps),
        cached=sum(s.queried and s.cached for s in ind.steps),
    )
    return replace(ind, instances=(score,))


def merge_runs(runs: Sequence[Individual]) -> Individual:
    """One individual's `evaluate_instance` runs, in the set's order, as one individual: the
    fitness is the mean of the total waits; steps and waits are the first instance's; a run
    that broke on any instance has no fitness."""
    first = runs[0]
    broken = next((ind for ind in runs if ind.fitness is None), None)
    fitness = mean_wait = None
    if broken is None:
        fitness = statistics.fmean(float(ind.fitness or 0.0) for ind in runs)
        mean_wait = statistics.fmean(float(ind.mean_wait_min or 0.0) for ind in runs)
    return replace(
        first,
        fitness=fitness,
        mean_wait_min=mean_wait,
        error=broken.error if broken is not None else None,
        wall_s=sum(ind.wall_s for ind in runs),
        instances=tuple(score for ind in runs for score in ind.instances),
    )
