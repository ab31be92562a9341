"""Nearest-available-taxi greedy: requests in FIFO order, each to the taxi that reaches it first."""

from __future__ import annotations

from modevolve.sim.state import Plan, PlanningState


class GreedyDispatcher:
    """For each request by (time, id), pick the taxi with the earliest arrival at its origin
    (available + TR[zone][origin], ties by taxi id) and append it to that taxi's route."""

    name = "greedy"

    def plan(self, state: PlanningState) -> Plan:
        city = state.city
        tt, idx = city.tt, city.index
        zone = {v.id: idx[v.zone] for v in state.vehicles}
        free = {v.id: v.available for v in state.vehicles}
        ids = sorted(zone)
        routes: dict[int, list[int]] = {}
        for q in sorted(state.requests, key=lambda q: (q.time, q.id)):
            o, d = idx[q.origin], idx[q.destination]
            best = min(ids, key=lambda v: (free[v] + int(tt[zone[v], o]), v))
            pickup = max(free[best] + int(tt[zone[best], o]), q.time)
            free[best] = pickup + int(tt[o, d])
            zone[best] = d
            routes.setdefault(best, []).append(q.id)
        return Plan({v: tuple(r) for v, r in routes.items()})
