"""The prompt blocks of the paper (appendix "Prompt Engineering"), one template each.

Every block starts with a marker line `## [NAME] title` so that a prompt can be checked (and read)
block by block: P_sys, P_geo, P_data, P_model, P_restriction, P_dyn, the parent (W2/W3), the
checker's feedback, the operator (W1/W2/W3) and the answer format.
"""

from __future__ import annotations

from dataclasses import dataclass

from modevolve.sim.state import PlanningState

#: Block name -> the marker its text starts with.
BLOCK_MARKERS: dict[str, str] = {
    "sys": "[P_sys]",
    "geo": "[P_geo]",
    "data": "[P_data]",
    "model": "[P_model]",
    "restriction": "[P_restriction]",
    "dyn": "[P_dyn]",
    "parent": "[Parent]",
    "feedback": "[Feedback]",
    "W1": "[W1]",
    "W2": "[W2]",
    "W3": "[W3]",
    "format": "[Format]",
}

#: The default level-1 objective of the model blueprint (c1 + c2 + c3 + 100 c4), as the LLM sees it.
DEFAULT_OBJECTIVE_CODE = """\
def dynamic_obj_func(self):
    cost1 = gb.quicksum(self.y[v, p] * self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] for v in self.taxi for p in self.passenger)
    cost2 = gb.quicksum(self.y[v, p] * self.distMatrix[self.taxi[v].start_pos][self.passenger[p].destination] for v in self.taxi for p in self.passenger)
    cost3 = gb.quicksum(self.y[v, p] * max(self.taxi[v].arrival_time - self.passenger[p].arrTime, 0) for v in self.taxi for p in self.passenger)
    cost4 = gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 2 for v in self.taxi)
    costs = [cost1, cost2, cost3, cost4]
    weights = [1, 1, 1, 100]
    objective = sum(w * c for w, c in zip(weights, costs))
    self.model.setObjective(objective, gb.GRB.MINIMIZE)
"""  # noqa: E501

DEFAULT_OBJECTIVE_DESCRIPTION = (
    "The blueprint's default objective: pickup travel time (cost1), start-to-destination travel "
    "time (cost2), how late the taxi becomes available after the request (cost3), and the square "
    "of each taxi's number of assigned passengers (cost4), weighted 1, 1, 1, 100."
)


@dataclass(frozen=True, slots=True)
class ParentInfo:
    """What TokenSelect keeps of a parent individual: its objective code, fitness, description.

    `fitness` is the parent's run score (the passengers' waiting time, lower is better) or None
    when it is not known.
    """

    code: str
    fitness: float | None = None
    description: str = ""


def _heading(name: str, title: str) -> str:
    return f"## {BLOCK_MARKERS[name]} {title}"


def sys_block() -> str:
    """P_sys: system architecture and the LLM's role (adaptive objective designer, not solver)."""
    return f"""{_heading("sys", "System architecture and role")}
You are the adaptive objective designer of a ride-hailing dispatch system. You do not dispatch \
taxis yourself: you write the objective function of an optimization model, and a mixed-integer \
solver computes the decisions.

System architecture:
- A simulator of the city streams its state (taxis and passenger requests) to a dispatcher at \
every decision step, receives the dispatcher's commands (for every taxi, the passengers to serve \
in order) and executes them until the next step.
- The dispatcher decomposes the dispatching problem into two levels:
  1. M_assign (first level, assignment): min_y L_assign(y | theta_LLM). The binary variable \
y[v,p] = 1 assigns passenger p to taxi v; each passenger is assigned to exactly one taxi. \
L_assign is the objective you design (theta_LLM).
  2. M_route (second level, routing): min_x L_route(x | y*). Given the assignment y*, the order in \
which each taxi picks up and drops off its passengers is optimized, taxi by taxi, to minimize the \
passengers' total waiting time (pickup time minus request time, when positive).
- The system is judged by the mean passenger waiting time over the whole simulation: lower is \
better.

Your role:
- Design the objective of the first-level assignment model M_assign so that the second-level \
routes give the passengers short waits, adapting it to the current state of the city.
- Output only objective function components compatible with the Gurobi solver API (gurobipy, \
imported as gb), following the template you are given and using only the model elements you are \
given. Your code is checked and compiled into the solver model; it is not run as free Python."""


def geo_block(state: PlanningState) -> str:
    """P_geo: the zones (ids and names) and the OD travel-time matrix in seconds."""
    city = state.city
    ids = city.zone_ids
    title = city.description or city.name
    lines = [
        _heading("geo", f"Geospatial context: {title}"),
        f"The service area has {len(ids)} zones. Every position (a taxi's start_pos, a "
        "passenger's origin and destination) is one of these zone ids.",
        "",
        "zone_id | name",
    ]
    lines += [f"{z} | {name}" for z, name in zip(ids, city.zone_names, strict=True)]
    width = max(4, *(len(str(z)) for z in ids), len(str(int(city.tt.max())))) + 1
    lines += [
        "",
        "Travel-time matrix W_OD of the zone graph (peak hour, whole seconds): the row is the "
        "origin zone id, the column the destination zone id; self.distMatrix[o][d] is the entry "
        "in row o, column d. It is not symmetric; travel within a zone takes 0 s.",
        "",
        "o\\d".rjust(width) + "".join(str(z).rjust(width) for z in ids),
    ]
    for i, z in enumerate(ids):
        row = "".join(str(int(x)).rjust(width) for x in city.tt[i])
        lines.append(str(z).rjust(width) + row)
    return "\n".join(lines)


_ARGUMENTS = """\
- self.y[v, p]: binary decision variable (gurobipy Var), keyed by (taxi id, passenger id); 1 when \
passenger p is assigned to taxi v.
- self.taxi: dict, taxi id -> taxi record with start_pos (int zone id) and arrival_time (int, \
seconds).
- self.passenger: dict, passenger id -> passenger record with origin (int zone id), destination \
(int zone id) and arrTime (int, seconds).
- self.distMatrix[o][d]: int, travel time in seconds from zone id o to zone id d.
- self.M: float, a big-M constant.
- self.model: the gurobipy model; gurobipy is imported as gb."""


def data_block() -> str:
    """P_data: the argument formats only (no class structure, constraint or default objective)."""
    return f"""{_heading("data", "Input data formats")}
The objective is written as the method dynamic_obj_func(self) of the first-level assignment model. \
Its arguments:
{_ARGUMENTS}"""


def model_block() -> str:
    """P_model: the first-level model blueprint as a class, with the default objective."""
    body = "\n".join("    " + ln if ln else ln for ln in DEFAULT_OBJECTIVE_CODE.splitlines())
    return f"""{_heading("model", "First-level assignment model blueprint")}
The class below is the first-level assignment model M_assign. You write its method \
dynamic_obj_func(self); the rest is fixed. The default objective shown is used when no valid \
objective is given.

```python
import gurobipy as gb


class Taxi:
    index: int  # position of the taxi in the batch: 0, 1, 2, ...
    start_pos: int  # zone id where the taxi becomes free: its zone, or its trip's drop-off zone
    arrival_time: int  # time (s) at which the taxi becomes free at start_pos


class Passenger:
    index: int  # position of the passenger in the batch: 0, 1, 2, ...
    origin: int  # pickup zone id
    destination: int  # drop-off zone id
    arrTime: int  # request time (s)


class FirstLevelAssignment:
    def __init__(self, taxi, passenger, distMatrix):
        self.model = gb.Model("first_level_assignment")
        self.taxi = taxi  # dict: taxi id -> Taxi
        self.passenger = passenger  # dict: passenger id -> Passenger
        self.distMatrix = distMatrix  # distMatrix[o][d]: travel time (s) from zone o to zone d
        self.M = 100000  # big-M constant
        self.y = self.model.addVars(
            self.taxi.keys(), self.passenger.keys(), vtype=gb.GRB.BINARY, name="y"
        )
        # each passenger is assigned to exactly one taxi
        self.model.addConstrs(
            gb.quicksum(self.y[v, p] for v in self.taxi) == 1 for p in self.passenger
        )

{body}

    def solve(self):
        self.dynamic_obj_func()
        self.model.optimize()
        return {{(v, p) for (v, p), var in self.y.items() if var.X > 0.5}}
```"""


_TEMPLATE = """\
def dynamic_obj_func(self):
    cost1 = [Proper Gurobi expression]
    cost2 = [Proper Gurobi expression]
    # Add more components as needed
    costs = [cost1, cost2]  # every component, in order

    # Custom weights (match costs length)
    weights = [
        [Your custom weight 1],
        [Your custom weight 2],
        # Add matching weights
    ]
    objective = sum(w*c for w,c in zip(weights, costs))
    self.model.setObjective(objective, gb.GRB.MINIMIZE)"""


def restriction_block() -> str:
    """P_restriction: admissible components, expression rules and the generation protocol."""
    return f"""{_heading("restriction", "Gurobi format restriction")}
Admissible components. The objective function must use only these class elements:
- Decision variables: binary assignments self.y[v,p] in {{0,1}}
- Static parameters: distance (travel-time) matrix self.distMatrix[o][d]; big-M constant self.M
- Taxi state (read-only): current position self.taxi[v].start_pos; availability time \
self.taxi[v].arrival_time
- Passenger state (read-only): origin/destination self.passenger[p].origin, \
self.passenger[p].destination; request time self.passenger[p].arrTime

Model specification mapping (concept | mathematical form | code):
- Assignment variable | y_(v,p) | self.y[v,p]
- Travel time matrix | TR_(o,d) | self.distMatrix
- Taxi availability | tau_v^avail | self.taxi[v].arrival_time
- Passenger request time | tau_p^req | self.passenger[p].arrTime
- Weighted sum | sum_i w_i c_i | sum(w * c for w, c in zip(weights, costs))

Expression construction rules. All objectives must adhere to:
1. Structural requirements:
   - Costs stored in list costs (1-5 elements)
   - Weights in list weights (length matching costs)
   - Final objective: sum(w*c for w,c in zip(weights, costs))
2. Gurobi expression rules:
   - Use gb.quicksum()/gb.max_()/gb.abs_() only when containing variables
   - Use sum()/max()/abs() when working with parameters
   - Quadratic terms via variable multiplication (y[v,p]*y[v,q])
   - Never multiply Gurobi variables with Gurobi expressions \
(invalid: y[v,p] * gb.max_(expression_with_vars, 0))
   - Never use Python if/else with Gurobi variables/expressions

Generation protocol. Use this template for a valid objective:
```python
{_TEMPLATE}
```"""


def dyn_block(state: PlanningState) -> str:
    """P_dyn: the live state at this step: taxis (position, availability), passengers (OD, time)."""
    vehicles = sorted(state.vehicles, key=lambda v: v.id)
    requests = sorted(state.requests, key=lambda q: (q.time, q.id))
    busy = sum(1 for v in vehicles if v.available > state.time)
    n_new, n_re = len(state.new_ids), len(state.replan_ids)
    last = state.n_steps - 1
    lines = [
        _heading("dyn", f"Dynamic state at decision step {state.step} (time t = {state.time} s)"),
        f"Decision steps run from 0 to {last}; requests occur within [0, {state.horizon}) s.",
        "",
        f"Taxis ({len(vehicles)}: {busy} busy until their arrival_time, {len(vehicles) - busy} "
        "free now): "
        "self.taxi[v].start_pos, self.taxi[v].arrival_time",
        "taxi_id,start_pos,arrival_time",
    ]
    lines += [f"{v.id},{v.zone},{v.available}" for v in vehicles]
    ahead = (
        " A request time later than t is a request announced in advance."
        if any(q.time > state.time for q in requests)
        else ""
    )
    lines += [
        "",
        f"Passengers to assign now ({len(requests)}: {n_new} new, {n_re} assigned earlier whose "
        "pickup has not started and are re-planned): self.passenger[p].origin, "
        f"self.passenger[p].destination, self.passenger[p].arrTime.{ahead}",
        "passenger_id,origin,destination,arrTime",
    ]
    lines += [f"{q.id},{q.origin},{q.destination},{q.time}" for q in requests]
    return "\n".join(lines)


def parent_block(parent: ParentInfo) -> str:
    """The parent individual as TokenSelect keeps it: its objective and its fitness only."""
    fit = "unknown" if parent.fitness is None else f"{parent.fitness:.6g}"
    desc = parent.description.strip() or "(no description)"
    return f"""{_heading("parent", "Parent objective from the previous run")}
Fitness of the parent (passenger waiting time of its simulation run; lower is better): {fit}
Description: {desc}
```python
{parent.code.strip()}
```"""


def feedback_block(feedback: str) -> str:
    """The checker's verdict on the previous step's answer, when that answer was refused."""
    return f"""{_heading("feedback", "Verdict on your previous answer")}
Your objective at the previous decision step was rejected, and the default objective was used \
instead. The checker said:
{feedback.strip()}
Do not repeat this error."""


W1_INSTRUCTION = "Please generate a new objective for first-level assignment model."

W2_INSTRUCTIONS = (
    "Temporal alignment: Incorporate taxi-passenger arrival time coordination.",
    "Resource weighting: Adaptive taxi utilization coefficients.",
    "Structural preservation: Maintain 50% legacy objective components.",
)

W3_INSTRUCTIONS = (
    "Emphasis on goals: design first-level decisions y[v,p] that minimize the expected "
    "second-level waiting: min sum_p E[ max(DP_p^(2nd) - t_p^arr, 0) | y[v,p] ], where "
    "DP_p^(2nd) is the time the second-level route picks passenger p up and t_p^arr its "
    "request time.",
    "Multi-horizon optimization: Joint current/future state consideration.",
    "Dynamic weight adaptation: Time-varying priority coefficients.",
)


def _enumerate(items: tuple[str, ...]) -> str:
    return "\n".join(f"({chr(ord('a') + i)}) {text}" for i, text in enumerate(items))


def operator_block(operator: str) -> str:
    """The operator's request: W1 random inference, W2 heuristic improvement, W3 innovation."""
    if operator == "W1":
        return f"{_heading('W1', 'Random inference')}\n{W1_INSTRUCTION}"
    if operator == "W2":
        return (
            f"{_heading('W2', 'Heuristic improvement')}\n"
            "Develop an improved objective function by refining the parent objective above "
            f"with this instruction block:\n{_enumerate(W2_INSTRUCTIONS)}"
        )
    if operator == "W3":
        return (
            f"{_heading('W3', 'Innovative generation')}\n"
            "Reinvent the objective function from the previous run (the parent objective above) "
            f"with this instruction block:\n{_enumerate(W3_INSTRUCTIONS)}"
        )
    raise ValueError(f"unknown operator {operator!r}; choose W1, W2 or W3")


def format_block() -> str:
    """The answer format: one JSON object with obj_description and obj_code."""
    example = (
        '{"obj_description": "<one paragraph: the idea of the objective and of each cost>", '
        '"obj_code": "def dynamic_obj_func(self):\\n    cost1 = ...\\n    ...\\n    '
        'self.model.setObjective(objective, gb.GRB.MINIMIZE)"}'
    )
    return f"""{_heading("format", "Answer format")}
Answer with exactly one JSON object and nothing else:
{example}
obj_code holds the complete function def dynamic_obj_func(self) as a JSON string (newlines \
written as \\n). Do not import anything and do not define other functions."""
