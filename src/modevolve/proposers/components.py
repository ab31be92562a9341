"""The offline proposer's library of objective components, each a term an LLM could write.

Every component is one Gurobi-style expression in the paper's format, written on one
`costN = ...` line; its integer parameters (a cap, a time window) are the only variable parts, so
the line can be recognised again in a parent's code. Weights are drawn on a log10 scale within the
component's range: the load terms need weights 2-4 orders of magnitude above the time terms (first
-job wait with weight 1 plus load square with weight 1e4 is the `first-job-wait` manual objective).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

_Y = "self.y[v, p]"
_VP = "for v in self.taxi for p in self.passenger"
_PICKUP = "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin]"
_LOAD = "gb.quicksum(self.y[v, p] for p in self.passenger)"
_ARRIVE = f"self.taxi[v].arrival_time + {_PICKUP}"
_RIDE = "self.distMatrix[self.passenger[p].origin][self.passenger[p].destination]"


@dataclass(frozen=True, slots=True)
class Component:
    """One cost term of a template library: `template` with `{name}` integer placeholders drawn
    from `params`. Both offline proposers use it: the hybrid's objective components (this
    module's `COMPONENTS`) and the priority components of FunSearch/EoH
    (`baselines.llm_search.offline.PARTS`).

    `log10_weight` is the (low, high) range of log10 of its weight; `group` is `time`, `load`
    or `pair`; `prior` is its relative chance of being drawn; `library` is the smallest library
    that draws it (`paper`: both; `best`: only the `best` preset's library, see `LIBRARIES`);
    `core` marks the priority components a program must keep one of.
    """

    name: str
    template: str
    description: str
    log10_weight: tuple[float, float]
    group: str = ""
    prior: float = 1.0
    params: tuple[tuple[str, tuple[int, ...]], ...] = ()
    library: str = "paper"
    core: bool = False
    pattern: re.Pattern[str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lo, hi = self.log10_weight
        if not lo <= hi:
            raise ValueError(f"component {self.name}: log10 weight range {lo}..{hi} is empty")
        regex = re.escape(self.template)
        for key, _values in self.params:
            regex = regex.replace(re.escape("{" + key + "}"), rf"(?P<{key}>-?\d+)")
        object.__setattr__(self, "pattern", re.compile(regex))

    def render(self, values: dict[str, int]) -> str:
        """The expression with its parameters filled in."""
        out = self.template
        for key, _ in self.params:
            out = out.replace("{" + key + "}", str(values[key]))
        return out

    def match(self, expr: str) -> dict[str, int] | None:
        """The parameters if `expr` is this component's expression, else None."""
        m = self.pattern.fullmatch(expr.strip())
        if m is None:
            return None
        return {key: int(m.group(key)) for key, _ in self.params}


COMPONENTS: tuple[Component, ...] = (
    Component(
        "pickup_distance",
        f"gb.quicksum({_Y} * {_PICKUP} {_VP})",
        "c1: travel time from the taxi's start to the pickup",
        (-1.0, 1.0),
        "time",
    ),
    Component(
        "start_to_destination",
        f"gb.quicksum({_Y} * self.distMatrix[self.taxi[v].start_pos]"
        f"[self.passenger[p].destination] {_VP})",
        "c2: travel time from the taxi's start to the passenger's destination",
        (-1.0, 0.5),
        "time",
        prior=0.6,
    ),
    Component(
        "availability_delay",
        f"gb.quicksum({_Y} * max(self.taxi[v].arrival_time - self.passenger[p].arrTime, 0) {_VP})",
        "c3: how late the taxi becomes free after the request",
        (-1.0, 1.0),
        "time",
    ),
    Component(
        "load_square",
        f"gb.quicksum({_LOAD} ** 2 for v in self.taxi)",
        "c4: square of each taxi's number of assigned passengers",
        (2.0, 4.5),
        "load",
        prior=2.0,
    ),
    Component(
        "first_job_wait",
        f"gb.quicksum({_Y} * max({_ARRIVE} - self.passenger[p].arrTime, 0) {_VP})",
        "first-job wait: the passenger's wait if served as the taxi's next job",
        (-0.5, 1.0),
        "time",
        prior=2.0,
    ),
    Component(
        "first_job_wait_sq",
        f"gb.quicksum({_Y} * max({_ARRIVE} - self.passenger[p].arrTime, 0) ** 2 {_VP})",
        "squared first-job wait: long waits weigh more",
        (-4.0, -2.0),
        "time",
        prior=0.7,
    ),
    Component(
        "earliness",
        f"gb.quicksum({_Y} * max(self.passenger[p].arrTime - self.taxi[v].arrival_time - "
        f"{_PICKUP}, 0) {_VP})",
        "earliness: how long the taxi would idle at the pickup before the request",
        (-2.0, 0.0),
        "time",
        prior=0.7,
    ),
    Component(
        "availability_time",
        f"gb.quicksum({_Y} * self.taxi[v].arrival_time {_VP})",
        "availability time: prefer taxis that become free early",
        (-2.0, 0.0),
        "time",
        prior=0.5,
    ),
    Component(
        "trip_duration",
        f"gb.quicksum({_Y} * ({_PICKUP} + self.distMatrix[self.passenger[p].origin]"
        f"[self.passenger[p].destination]) {_VP})",
        "trip duration: pickup travel plus the ride itself",
        (-1.0, 0.5),
        "time",
        prior=0.6,
    ),
    Component(
        "busy_taxi",
        f"gb.quicksum({_Y} * (1 if self.taxi[v].arrival_time > self.passenger[p].arrTime "
        f"else 0) {_VP})",
        "busy-taxi penalty: the taxi is still busy at the request time",
        (1.0, 3.0),
        "time",
        prior=0.7,
    ),
    Component(
        "load_over_cap",
        f"gb.quicksum(gb.max_({_LOAD} - {{cap}}, 0) for v in self.taxi)",
        "load above a soft cap of passengers per taxi",
        (2.0, 4.0),
        "load",
        prior=0.8,
        params=(("cap", (1, 2, 3)),),
    ),
    Component(
        "load_deviation",
        f"gb.quicksum(({_LOAD} - len(self.passenger) / len(self.taxi)) ** 2 for v in self.taxi)",
        "squared deviation of each taxi's load from the mean load",
        (2.0, 4.5),
        "load",
        prior=0.6,
    ),
    Component(
        "idle_taxi_priority",
        f"gb.quicksum(gb.max_(1 - {_LOAD}, 0) for v in self.taxi if self.taxi[v].arrival_time "
        "<= min(self.taxi[u].arrival_time for u in self.taxi))",
        "idle-taxi priority: taxis free now (earliest availability) left without a passenger",
        (1.0, 3.0),
        "load",
        prior=0.5,
    ),
    Component(
        "dropoff_pickup_chaining",
        "gb.quicksum(self.y[v, p] * self.y[v, q] * self.distMatrix[self.passenger[p].destination]"
        "[self.passenger[q].origin] for (tp, p), (tq, q) in zip(sorted((self.passenger[p].arrTime"
        ", p) for p in self.passenger), sorted((self.passenger[q].arrTime, q) for q in "
        "self.passenger)[1:]) if tq - tp <= {window} for v in self.taxi "
        "if self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] <= {radius})",
        "drop-off-to-pickup chaining: travel from p's drop-off to the pickup of the next request "
        "q (within a window) when one taxi near p's pickup serves both",
        (-2.0, 0.0),
        "pair",
        prior=0.2,
        params=(("window", (60, 120, 300)), ("radius", (0, 300))),
    ),
)

#: Drawn only by the `best` preset's library: with level 1 in rounds (`dispatch/rounds.py`) a
#: taxi's `arrival_time` and `start_pos` are its state after the passengers it took in earlier
#: rounds, so these terms price chains (when it reaches the next pickup, when it is free again).
EXTENDED: tuple[Component, ...] = (
    Component(
        "reach_time",
        f"gb.quicksum({_Y} * ({_ARRIVE}) {_VP})",
        "reach time: when the taxi reaches the pickup (its current route's end plus the drive)",
        (-0.5, 0.5),
        "time",
        prior=1.5,
        library="best",
    ),
    Component(
        "dropoff_time",
        f"gb.quicksum({_Y} * (max({_ARRIVE}, self.passenger[p].arrTime) + {_RIDE}) {_VP})",
        "drop-off time: when the taxi would be free again after serving the passenger",
        (-1.0, 0.3),
        "time",
        prior=1.5,
        library="best",
    ),
)
COMPONENTS = COMPONENTS + EXTENDED
#: The component libraries of the offline proposer: `paper` (the default) and `best`.
LIBRARIES: dict[str, tuple[Component, ...]] = {
    "paper": tuple(c for c in COMPONENTS if c.library == "paper"),
    "best": COMPONENTS,
}

BY_NAME: dict[str, Component] = {c.name: c for c in COMPONENTS}
#: The blueprint's default objective c1 + c2 + c3 + 100 c4 in library terms.
DEFAULT_TERMS: tuple[tuple[str, float], ...] = (
    ("pickup_distance", 1.0),
    ("start_to_destination", 1.0),
    ("availability_delay", 1.0),
    ("load_square", 100.0),
)


@dataclass(frozen=True, slots=True)
class Term:
    """A component with its parameters and weight, as one line of an objective (or, with
    `lookup` the priority components, of a priority function)."""

    #: The components its `name` is looked up in.
    lookup: ClassVar[Mapping[str, Component]] = BY_NAME

    name: str
    weight: float
    params: tuple[tuple[str, int], ...] = ()

    @property
    def component(self) -> Component:
        return self.lookup[self.name]

    def expression(self) -> str:
        return self.component.render(dict(self.params))


def format_weight(w: float) -> str:
    """A weight with 2 significant digits, as a Python literal (`10000`, `0.012`, `1.5`)."""
    value = float(f"{w:.2g}")
    if value.is_integer() and abs(value) < 1e7:
        return str(int(value))
    return f"{value:.2g}"


def round_weight(w: float) -> float:
    return float(format_weight(w))


def render_code(terms: tuple[Term, ...]) -> str:
    """The canonical `dynamic_obj_func`: one `costN = ...` line per term, then the weighted sum."""
    if not 1 <= len(terms) <= 5:
        raise ValueError(f"an objective has 1-5 cost terms, got {len(terms)}")
    lines = ["def dynamic_obj_func(self):"]
    lines += [f"    cost{i} = {t.expression()}" for i, t in enumerate(terms, 1)]
    lines.append(f"    costs = [{', '.join(f'cost{i}' for i in range(1, len(terms) + 1))}]")
    lines.append(f"    weights = [{', '.join(format_weight(t.weight) for t in terms)}]")
    lines.append("    objective = sum(w * c for w, c in zip(weights, costs))")
    lines.append("    self.model.setObjective(objective, gb.GRB.MINIMIZE)")
    return "\n".join(lines) + "\n"


_COST = re.compile(r"^\s*cost(\d+)\s*=\s*(.+?)\s*$")
_COSTS = re.compile(r"^\s*costs\s*=\s*\[([^\]]*)\]\s*$")
_WEIGHTS = re.compile(r"^\s*weights\s*=\s*\[([^\]]*)\]\s*$")
_NUMBER = re.compile(r"^[+]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


def read_terms(code: str) -> tuple[Term, ...] | None:
    """The terms of code written in the canonical form (the blueprint's default included), or
    None if any cost line is not a library component or the lists do not match."""
    costs: dict[int, tuple[str, dict[str, int]]] = {}
    order: list[int] | None = None
    weights: list[float] | None = None
    for line in code.splitlines():
        if m := _COST.match(line):
            found = _recognise(m.group(2))
            if found is None:
                return None
            costs[int(m.group(1))] = found
        elif m := _COSTS.match(line):
            names = [s.strip() for s in m.group(1).split(",") if s.strip()]
            if not all(re.fullmatch(r"cost\d+", s) for s in names):
                return None
            order = [int(s[4:]) for s in names]
        elif m := _WEIGHTS.match(line):
            parts = [s.strip() for s in m.group(1).split(",") if s.strip()]
            if not all(_NUMBER.match(s) for s in parts):
                return None
            weights = [float(s) for s in parts]
    if order is None or weights is None or len(order) != len(weights) or not order:
        return None
    if sorted(order) != sorted(costs) or len(set(order)) != len(order):
        return None
    terms = []
    for k, w in zip(order, weights, strict=True):
        name, params = costs[k]
        if not (w > 0 and math.isfinite(w)):
            return None
        order_of = BY_NAME[name].params
        terms.append(Term(name, w, tuple((key, params[key]) for key, _ in order_of)))
    if len({t.name for t in terms}) != len(terms):
        return None
    return tuple(terms)


def _recognise(expr: str) -> tuple[str, dict[str, int]] | None:
    for comp in COMPONENTS:
        params = comp.match(expr)
        if params is not None:
            return comp.name, params
    return None
