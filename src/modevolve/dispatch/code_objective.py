"""Objective code (an LLM's answer, or a file in the same format) as a level-1 objective.

The text is parsed and checked by `modevolve.objective_code` and compiled for each step into the
canonical form that level 1 routes on; nothing is executed by Python. A refused program raises
`ObjectiveCodeError`, which the dispatcher turns into a fallback to the default objective (as in
the paper), or into an error for an objective a user gave (`TwoLevelDispatcher(fallbacks=...)`).
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from modevolve.dispatch.assignment import Objective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.presets import Preset
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.replay_manifest import read_manifest
from modevolve.errors import DataError, ModevolveError
from modevolve.objective_code import (
    ObjectiveCodeError,
    ObjectiveContext,
    ObjectiveProgram,
    SolverAlgebra,
    parse_answer,
)
from modevolve.objective_code.canonical import (
    MAX_PAIRS,
    CanonicalObjective,
    CanonicalTooLarge,
    from_expression,
    too_many_pairs,
)
from modevolve.objective_code.chain_proof import chain_proof
from modevolve.objective_code.vectorize import NotVectorizable, vectorize
from modevolve.objective_code.verdict import Verdict
from modevolve.sim.state import PlanningState
from modevolve.solvers import Model
from modevolve.userfiles import read_text

if TYPE_CHECKING:
    from modevolve.objective_code.algebra import Algebra

#: Interpreter work allowed per (taxi, passenger) pair of a step on the scalar path (the
#: vectorised compiler has no loop counts; its caps are on the canonical form's size).
WORK_PER_PAIR = 60


class CodeObjective:
    """A checked objective program; `canonical(problem)` compiles it for one step.

    The program is first compiled by the vectorising compiler (arrays over taxis and
    passengers, straight to the canonical form); what it does not cover is interpreted exactly
    by the scalar interpreter over solver expressions, whose result is brought to the same
    canonical form. `on_build(canonical | None, error | None)` reports each step's outcome, and
    `last_compile` says which compiler ran and why. `origin` names the file it was read from."""

    def __init__(
        self,
        program: ObjectiveProgram,
        name: str = "code",
        on_build: Callable[[CanonicalObjective | None, ObjectiveCodeError | None], None]
        | None = None,
    ) -> None:
        self.program = program
        self.name = name
        self.on_build = on_build
        self.last_compile: tuple[str, str] = ("", "")
        self.origin = ""
        #: The static proof that level 1 may compile it on the kept taxis alone (None: not
        #: proven; `objective_code.chain_proof`).
        self.chain_proof = chain_proof(program)
        #: Whether the proof's linear term has given the compiler's zone-table rows bit for
        #: bit (None: not yet compared; `dispatch.assignment.proven_rows`).
        self.terms_checked: bool | None = None

    @classmethod
    def from_text(cls, text: str, name: str = "code") -> CodeObjective:
        """Parse raw answer text (JSON, fenced code or a bare function)."""
        return cls(parse_answer(text), name)

    @classmethod
    def from_file(cls, path: str | Path) -> CodeObjective:
        """Read a file (or `-` for stdin) of objective code in the paper's format."""
        if str(path) == "-":
            text, p, name = sys.stdin.read(), Path("stdin"), "stdin"
        else:
            p = Path(path)
            text, name = read_text(p), p.stem
        try:
            obj = cls.from_text(text, name)
        except ObjectiveCodeError as e:
            raise ModevolveError(f"{p}: {e.verdict.message}") from None
        obj.origin = str(p)
        return obj

    def canonical(self, problem: AssignmentProblem) -> CanonicalObjective:
        """The step's objective in canonical form; ObjectiveCodeError when refused."""
        try:
            canon = self._compile(problem)
            if canon.n_pairs > MAX_PAIRS:
                raise CanonicalTooLarge(too_many_pairs(canon.n_pairs))
            if not is_finite(canon):
                raise ObjectiveCodeError(
                    Verdict.failure("solver", NON_FINITE, notes=self.program.notes)
                )
        except CanonicalTooLarge as e:
            verdict = Verdict.failure("too_large", str(e), notes=self.program.notes)
            error = ObjectiveCodeError(verdict)
            if self.on_build:
                self.on_build(None, error)
            raise error from None
        except ObjectiveCodeError as e:
            if self.on_build:
                self.on_build(None, e)
            raise
        if self.on_build:
            self.on_build(canon, None)
        return canon

    def _compile(self, problem: AssignmentProblem) -> CanonicalObjective:
        try:
            canon = vectorize(self.program, problem)
        except NotVectorizable as e:
            self.last_compile = ("scalar", e.reason)
            return scalar_canonical(self.program, problem)
        self.last_compile = ("vectorized", "")
        return canon


#: The verdict on an objective with an inf or nan coefficient (the MILP lowering's words).
NON_FINITE = (
    "The objective has a non-finite coefficient (nan or inf). Check the data it multiplies with "
    "variables (e.g. distances to unreachable zones) and replace inf/nan by a large finite penalty."
)


def is_finite(canon: CanonicalObjective) -> bool:
    """Every number of the canonical form is finite (the algebraic routes would solve an inf or
    nan cost into an arbitrary assignment; the MILP route refuses it: `NON_FINITE`)."""
    parts: list[Any] = [canon.constant, canon.linear]
    if canon.pairs is not None:
        parts.append(canon.pairs[2])
    for term in canon.loads:
        parts += [term.weight, *(x for pair in term.affine for x in pair)]
        parts.append(0.0 if term.constant is None else term.constant)
    return all(bool(np.isfinite(np.asarray(x, dtype=np.float64)).all()) for x in parts)


def scalar_canonical(
    program: ObjectiveProgram, problem: AssignmentProblem, context: ObjectiveContext | None = None
) -> CanonicalObjective:
    """Interpret `program` over fresh solver variables and bring the result to canonical form."""
    nv, npas = problem.n_taxis, problem.n_passengers
    model = Model("level1")
    y = model.add_binaries(nv * npas, "y").reshape(nv, npas)
    ymap = {
        (int(tid), int(pid)): model.var(int(y[v, p]))
        for v, tid in enumerate(problem.taxi_ids)
        for p, pid in enumerate(problem.passenger_ids)
    }
    context = ObjectiveContext.from_problem(problem) if context is None else context
    budget = WORK_PER_PAIR * len(ymap)
    if budget > program.limits.max_iterations:  # the default cap is sized for small steps
        program = replace(program, limits=replace(program.limits, max_iterations=budget))
    # `SolverAlgebra.leaf_types` is inferred as frozenset[type[Var]], which the (mutable)
    # protocol member frozenset[type] does not accept; it is an `Algebra`.
    algebra = cast("Algebra", SolverAlgebra())
    built = program.build(context.with_y(ymap), algebra)
    return from_expression(
        built.expr,
        nv,
        npas,
        maximize=built.sense == "maximize",
        notes=built.notes,
        max_pairs=MAX_PAIRS,
    )


FALLBACK_MARKER = "# modevolve: this step fell back to the default objective"


class StepwiseObjective:
    """One objective file per decision step (`step_000.txt`, ...), as an evolution's best
        individual writes them; a step without its own file uses the latest earlier one. A file that
    starts with `FALLBACK_MARKER` stands for the manual default objective (what the step used).
    `manifest` is how the folder's run was simulated (`dispatch.replay_manifest`: its
    `replay.json`, else its run's `config.json`; None for a hand-made folder) and `preset` its
    preset, which `make_planner("two-level", objective=...)` replays with."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        files = sorted(self.folder.glob("step_*"))
        if not files:
            raise ModevolveError(f"{self.folder}: no step_*.txt objective files")
        steps = {f: step_number(f) for f in files}
        if len(set(steps.values())) != len(steps):
            k = next(k for k in steps.values() if list(steps.values()).count(k) > 1)
            twins = ", ".join(f.name for f, n in steps.items() if n == k)
            raise DataError(f"{self.folder}: two files for decision step {k} ({twins})")
        self.by_step = {n: _step_objective(f) for f, n in steps.items()}
        self.name = f"stepwise:{self.folder.name}"
        self.manifest = read_manifest(self.folder)
        #: The preset of the evolution that wrote the folder (`dispatch.presets`), if recorded.
        self.preset: Preset | None = self.manifest.preset if self.manifest is not None else None

    def __call__(self, state: PlanningState, problem: AssignmentProblem) -> Objective:
        earlier = [k for k in self.by_step if k <= state.step]
        return self.by_step[max(earlier) if earlier else min(self.by_step)]


#: The name of a step's objective file: `step_000.txt` (three or more digits).
STEP_FILE = re.compile(r"step_(\d{3,6})\.txt")


def step_number(path: Path) -> int:
    """The decision step of a `step_NNN.txt` file; a `DataError` for any other `step_*` name."""
    m = STEP_FILE.fullmatch(path.name)
    if m is None:
        raise DataError(
            f"{path}: odd file name in a steps folder; step files are named step_NNN.txt "
            "(step_000.txt, step_001.txt, ...): rename or remove it"
        )
    return int(m.group(1))


def _step_objective(path: Path) -> Objective:
    text = read_text(path)
    if text.startswith(FALLBACK_MARKER):
        return manual_objective("default")
    return CodeObjective.from_file(path)
