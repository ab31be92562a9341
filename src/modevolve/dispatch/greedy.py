"""Nearest-available-taxi greedy: requests in FIFO order, each to the taxi that reaches it first."""

from __future__ import annotations

import numpy as np

from modevolve.dispatch.problem import AssignmentProblem
from modevolve.sim.state import Plan, PlanningState


class GreedyDispatcher:
    """For each request by (time, id), pick the taxi with the earliest arrival at its origin
    (available + TR[zone][origin], ties by taxi id) and append it to that taxi's route."""

    name = "greedy"

    def plan(self, state: PlanningState) -> Plan:
        p = AssignmentProblem.from_state(state)  # taxis sorted by id, requests by (time, id)
        zone, free = p.start.copy(), p.available.copy()
        routes: dict[int, list[int]] = {}
        for j in range(p.n_passengers):
            o, d = p.origin[j], p.destination[j]
            arrive = free + p.tt[zone, o]
            best = int(np.argmin(arrive))  # first minimum = smallest taxi id
            free[best] = max(int(arrive[best]), int(p.request[j])) + int(p.tt[o, d])
            zone[best] = d
            routes.setdefault(int(p.taxi_ids[best]), []).append(int(p.passenger_ids[j]))
        return Plan({v: tuple(r) for v, r in routes.items()})
