"""Objective code (an LLM's answer, or a file in the same format) as a level-1 objective.

The text is parsed and checked by `modevolve.objective_code` and interpreted against the step's
solver variables; nothing is executed by Python. A refused program raises `ObjectiveCodeError`,
which the dispatcher turns into a fallback to the default objective (as in the paper).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from modevolve.dispatch.assignment import Objective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.errors import ModevolveError
from modevolve.objective_code import (
    BuiltObjective,
    ObjectiveCodeError,
    ObjectiveContext,
    ObjectiveProgram,
    SolverAlgebra,
    parse_answer,
)
from modevolve.sim.state import PlanningState
from modevolve.solvers import Model

#: Interpreter work allowed per (taxi, passenger) pair of a step: the paper's objectives need a
#: few units per pair and component; hostile code is still stopped by the other caps.
WORK_PER_PAIR = 60


class CodeObjective:
    """A checked objective program; `add_to` compiles it onto a level-1 model."""

    def __init__(
        self,
        program: ObjectiveProgram,
        name: str = "code",
        on_build: Callable[[BuiltObjective | None, ObjectiveCodeError | None], None] | None = None,
    ) -> None:
        self.program = program
        self.name = name
        self.on_build = on_build

    @classmethod
    def from_text(cls, text: str, name: str = "code") -> CodeObjective:
        """Parse raw answer text (JSON, fenced code or a bare function)."""
        return cls(parse_answer(text), name)

    @classmethod
    def from_file(cls, path: str | Path) -> CodeObjective:
        """Read a file (or `-` for stdin) of objective code in the paper's format."""
        if str(path) == "-":
            return cls.from_text(sys.stdin.read(), "stdin")
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as e:
            raise ModevolveError(f"{p}: cannot read objective file ({e})") from None
        try:
            return cls.from_text(text, p.stem)
        except ObjectiveCodeError as e:
            raise ModevolveError(f"{p}: {e.verdict.message}") from None

    def add_to(self, model: Model, problem: AssignmentProblem, y: np.ndarray) -> None:
        ymap = {
            (int(tid), int(pid)): model.var(int(y[v, p]))
            for v, tid in enumerate(problem.taxi_ids)
            for p, pid in enumerate(problem.passenger_ids)
        }
        context = ObjectiveContext.from_problem(problem, y=ymap)
        program = self.program
        budget = WORK_PER_PAIR * len(ymap)
        if budget > program.limits.max_iterations:  # the default cap is sized for small steps
            program = replace(program, limits=replace(program.limits, max_iterations=budget))
        try:
            built = program.build(context, SolverAlgebra())
            model.set_objective(built.expr, "max" if built.sense == "maximize" else "min")
        except ObjectiveCodeError as e:
            if self.on_build:
                self.on_build(None, e)
            raise
        if self.on_build:
            self.on_build(built, None)


FALLBACK_MARKER = "# modevolve: this step fell back to the default objective"


class StepwiseObjective:
    """One objective file per decision step (`step_000.txt`, ...), as an evolution's best
        individual writes them; a step without its own file uses the latest earlier one. A file that
    starts with `FALLBACK_MARKER` stands for the manual default objective (what the step used)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        files = sorted(self.folder.glob("step_*.txt"))
        if not files:
            raise ModevolveError(f"{self.folder}: no step_*.txt objective files")
        self.by_step = {int(f.stem.split("_")[1]): _step_objective(f) for f in files}
        self.name = f"stepwise:{self.folder.name}"

    def __call__(self, state: PlanningState, problem: AssignmentProblem) -> Objective:
        earlier = [k for k in self.by_step if k <= state.step]
        return self.by_step[max(earlier) if earlier else min(self.by_step)]


def _step_objective(path: Path) -> Objective:
    text = path.read_text(encoding="utf-8")
    if text.startswith(FALLBACK_MARKER):
        return manual_objective("default")
    return CodeObjective.from_file(path)
