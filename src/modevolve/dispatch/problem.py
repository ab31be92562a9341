"""One decision step's level-1 data as arrays (taxis x passengers), built from a PlanningState."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modevolve.objective_code.vectorize_step import StepProblem
from modevolve.sim.state import PlanningState


@dataclass(frozen=True, eq=False)
class AssignmentProblem(StepProblem):
    """Taxis (rows) and passengers (columns) of one step, zones as indices into `tt`.

    `start`/`available` are each taxi's start zone index and available time (the paper's
    `self.taxi[v].start_pos` / `.arrival_time`); `origin`/`destination`/`request` the passengers'
    (`self.passenger[p].origin` / `.destination` / `.arrTime`); `objective_code/step_fields.py`
    names each value in every shape of a step. Ids keep the caller's labels.
    The step's fields are `StepProblem`'s (what the vectorising compiler reads), then `time`.
    """

    time: int = 0

    @classmethod
    def from_state(cls, state: PlanningState) -> AssignmentProblem:
        idx = state.city.index
        vs = sorted(state.vehicles, key=lambda v: v.id)
        qs = sorted(state.requests, key=lambda q: (q.time, q.id))
        i64 = np.int64
        return cls(
            taxi_ids=np.array([v.id for v in vs], dtype=i64),
            start=np.array([idx[v.zone] for v in vs], dtype=i64),
            available=np.array([v.available for v in vs], dtype=i64),
            passenger_ids=np.array([q.id for q in qs], dtype=i64),
            origin=np.array([idx[q.origin] for q in qs], dtype=i64),
            destination=np.array([idx[q.destination] for q in qs], dtype=i64),
            request=np.array([q.time for q in qs], dtype=i64),
            tt=state.city.tt,
            zone_ids=state.city.zone_ids,
            time=state.time,
        )
