"""The paper's manual level-1 objectives (Tables 1-2), as the authors' code computes them.

Components (each a taxis x passengers cost matrix, multiplied by y[v,p]):
  c1 = TR[start_v][origin_p]                 distance to the pickup
  c2 = TR[start_v][destination_p]            start to the passenger's destination (as released)
  c3 = max(available_v - request_p, 0)       temporal: how late the taxi is free
  c4 = sum_v (sum_p y[v,p])^2                utilisation: load square over the current batch
  first_job_wait = max(available_v + TR[start_v][origin_p] - request_p, 0)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from modevolve.dispatch.problem import AssignmentProblem
from modevolve.errors import ModevolveError
from modevolve.registry import MANUAL_OBJECTIVE_SPECS


def _costs(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def _zone_table(p: AssignmentProblem, zones: np.ndarray) -> np.ndarray:
    """TR[start_v][zones_q] as a taxis x len(zones) matrix (columns first: one small gather,
    then whole rows; the same entries as `tt[start[:, None], zones[None, :]]`)."""
    return np.asarray(p.tt[:, zones][p.start])


def c1_pickup_distance(p: AssignmentProblem) -> np.ndarray:
    return _costs(_zone_table(p, p.origin))


def c2_destination_distance(p: AssignmentProblem) -> np.ndarray:
    return _costs(_zone_table(p, p.destination))


def c3_temporal(p: AssignmentProblem) -> np.ndarray:
    return _costs(np.maximum(p.available[:, None] - p.request[None, :], 0))


def first_job_wait(p: AssignmentProblem) -> np.ndarray:
    """The wait each passenger would have as its taxi's next job."""
    arrive = p.available[:, None] + _zone_table(p, p.origin)
    return _costs(np.maximum(arrive - p.request[None, :], 0))


COMPONENTS: dict[str, Callable[[AssignmentProblem], np.ndarray]] = {
    "c1": c1_pickup_distance,
    "c2": c2_destination_distance,
    "c3": c3_temporal,
    "first_job_wait": first_job_wait,
}


@dataclass(frozen=True)
class LinearLoadObjective:
    """sum_{v,p} y[v,p] * (sum_k w_k C_k[v,p]) + load_weight * sum_v (sum_p y[v,p])^2."""

    name: str
    weights: Mapping[str, float]
    load_weight: float = 0.0
    description: str = ""
    _frozen: Mapping[str, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        unknown = set(self.weights) - set(COMPONENTS)
        if unknown:
            raise ModevolveError(f"objective {self.name}: unknown components {sorted(unknown)}")
        object.__setattr__(self, "_frozen", MappingProxyType(dict(self.weights)))

    def cost_matrix(self, problem: AssignmentProblem) -> np.ndarray:
        """The linear part as a taxis x passengers matrix."""
        cost = np.zeros((problem.n_taxis, problem.n_passengers))
        for key, w in self.weights.items():
            if w:
                cost += w * COMPONENTS[key](problem)
        return cost

    def value(self, problem: AssignmentProblem, assign: np.ndarray) -> float:
        """Objective value of a 0/1 taxis x passengers matrix (for tests and reports)."""
        load = assign.sum(axis=1)
        return float(
            (self.cost_matrix(problem) * assign).sum() + self.load_weight * (load**2).sum()
        )


#: The manual objectives by name, built from their one declaration
#: (`modevolve.registry.MANUAL_OBJECTIVE_SPECS`, which also registers each as a method).
MANUAL_OBJECTIVES: dict[str, LinearLoadObjective] = {
    o.name: LinearLoadObjective(o.name, dict(o.weights), o.load_weight, o.description)
    for o in MANUAL_OBJECTIVE_SPECS
}


def manual_objective(name: str) -> LinearLoadObjective:
    try:
        return MANUAL_OBJECTIVES[name]
    except KeyError:
        raise ModevolveError(
            f"unknown objective {name!r}; choose one of {', '.join(MANUAL_OBJECTIVES)} or a file"
        ) from None


def _code(terms: dict[str, str], weights: dict[str, float]) -> str:
    """The paper's objective-code format for a weighted sum of named cost terms."""
    lines = ["def dynamic_obj_func(self):"]
    lines += [f"    {name} = {expr}" for name, expr in terms.items()]
    total = " + ".join(f"{weights[n]:g} * {n}" for n in terms)
    lines.append(f"    self.model.setObjective({total}, gb.GRB.MINIMIZE)")
    return "\n".join(lines) + "\n"


_PAIRS = "for v in self.taxi for p in self.passenger"
_TERMS = {
    "c1": f"gb.quicksum(self.y[v, p] * self.distMatrix[self.taxi[v].start_pos]"
    f"[self.passenger[p].origin] {_PAIRS})",
    "c2": f"gb.quicksum(self.y[v, p] * self.distMatrix[self.taxi[v].start_pos]"
    f"[self.passenger[p].destination] {_PAIRS})",
    "c3": f"gb.quicksum(self.y[v, p] * max(self.taxi[v].arrival_time - self.passenger[p].arrTime,"
    f" 0) {_PAIRS})",
    "first_job_wait": "gb.quicksum(self.y[v, p] * max(self.taxi[v].arrival_time + "
    "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] - "
    f"self.passenger[p].arrTime, 0) {_PAIRS})",
    "c4": "gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 2 for v in self.taxi)",
}

#: Each manual objective written as objective code in the paper's format (it compiles to the
#: same canonical form and takes the same level-1 route as the built-in; tested).
MANUAL_OBJECTIVE_CODE: dict[str, str] = {
    name: _code(
        {k: _TERMS[k] for k in (*o.weights, *(["c4"] if o.load_weight else []))},
        {**dict(o.weights), "c4": o.load_weight},
    )
    for name, o in MANUAL_OBJECTIVES.items()
}
