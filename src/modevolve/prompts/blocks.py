"""The prompt blocks of the paper (appendix "Prompt Engineering"), one template each.

Every block starts with a marker line `## [NAME] title` so that a prompt can be checked (and read)
block by block: P_sys, P_geo, P_data, P_model, P_restriction, P_dyn, the parent (W2/W3), the
checker's feedback, the operator (W1/W2/W3) and the answer format. What the LLM is told it may
and may not write is generated from the checker's allow-list (`objective_code/allowlist.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from modevolve.objective_code import allowlist as al
from modevolve.objective_code.context import DEFAULT_M
from modevolve.objective_code.step_fields import Record, csv_header, csv_row, fields_of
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
#: It is the objective the release's dispatcher runs, and ours falls back to
#: (docs/paper-semantics.md "Level 1 and level 2 as released"); the blueprint text of the
#: authors' prompt shows a variant whose cost3 is the origin-to-destination travel time (issue
#: 14). We show the one actually used, so that "used when no valid objective is given" is true.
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
class ParentStep:
    """One decision step of the parent as its prompt shows it: the objective it answered (None
    when nothing could be extracted) and the checker's verdict (`message` when refused)."""

    step: int
    time: int
    ok: bool
    code: str | None
    description: str = ""
    message: str = ""


@dataclass(frozen=True, slots=True)
class ParentInfo:
    """What TokenSelect keeps of a parent individual: its objective code, fitness, description.

    `code` is the parent's objective used at the child's decision step (what W2/W3 refine).
    `fitness` is the parent's run score, the total passenger wait in seconds (lower is better),
    or None when it is not known; `n_passengers` and `mean_wait_min` give its scale. `steps`,
    when given, are the parent's objectives and verdicts at every step it queried; the block
    shows them (oldest dropped first beyond the token budget) instead of `code` alone.
    """

    code: str
    fitness: float | None = None
    description: str = ""
    n_passengers: int | None = None
    mean_wait_min: float | None = None
    steps: tuple[ParentStep, ...] = ()


@dataclass(frozen=True, slots=True)
class Feedback:
    """The checker's verdict on the previous step's answer: its message for the LLM, the line it
    names, and the checked code (so the block can quote that line; None when nothing could be
    extracted)."""

    message: str
    line: int | None = None
    code: str | None = None


#: Token budget of the parent block (estimated tokens, see `estimate_tokens`).
PARENT_TOKEN_BUDGET = 1500
#: Lines of context quoted on each side of the line a refusal names.
FEEDBACK_CONTEXT_LINES = 1
#: What `estimate_tokens` is, in the words of every display of its numbers.
TOKEN_ESTIMATE_LABEL = "≈ tokens (estimate, no tokenizer: 1 per 4 characters)"


def estimate_tokens(text: str) -> int:
    """A tokenizer-free estimate of the tokens of `text`: one per 4 characters, rounded up."""
    return math.ceil(len(text) / 4)


def _heading(name: str, title: str) -> str:
    return f"## {BLOCK_MARKERS[name]} {title}"


# "Ensure full utilization of taxis" is the authors' release's wording (issue 14); the paper
# asks the same of its EoH baseline ("minimize passenger waiting time while ensuring balanced and
# efficient taxi utilization", section "Baselines") and of W2 ("adaptive taxi utilization").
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
better. A run's fitness is the total waiting time of its passengers in seconds (the mean is that \
total divided by the number of passengers).

Your role:
- Design the objective of the first-level assignment model M_assign so that the second-level \
routes give the passengers short waits, adapting it to the current state of the city.
- Ensure full utilization of taxis.
- Output only objective function components compatible with the Gurobi solver API (gurobipy, \
available as gb without an import), following the template you are given and using only the \
model elements you are given. Your code is checked and compiled into the solver model; it is \
not run as free Python."""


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


def _fields(members: tuple[al.Allowed, ...]) -> str:
    return "; ".join(f"{m.name} ({m.meaning})" for m in al.shown(members))


def _arguments() -> str:
    """The input formats, from the allow-list's words (P_data)."""
    m = {e.name: e.meaning for e in al.SELF_MEMBERS}
    rows = [
        f"{m['self.y']} (a gurobipy binary Var).",
        f"{m['self.taxi']}. A taxi record has {_fields(al.TAXI_MEMBERS)}.",
        f"{m['self.passenger']}. A passenger record has {_fields(al.PASSENGER_MEMBERS)}.",
        f"{m['self.distMatrix']} (int).",
        f"{m['self.M']}.",
        f"{m['self.model']}; gurobipy is available as gb.",
    ]
    return "\n".join(f"- {row}" for row in rows)


def data_block() -> str:
    """P_data: the argument formats only (no class structure, constraint or default objective)."""
    return f"""{_heading("data", "Input data formats")}
The objective is written as the method dynamic_obj_func(self) of the first-level assignment model. \
Its arguments:
{_arguments()}"""


def _record(members: tuple[al.Allowed, ...]) -> str:
    return "\n".join(f"    {m.name}: int  # {m.meaning}" for m in al.shown(members))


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
{_record(al.TAXI_MEMBERS)}


class Passenger:
{_record(al.PASSENGER_MEMBERS)}


class FirstLevelAssignment:
    def __init__(self, taxi, passenger, distMatrix):
        self.model = gb.Model("first_level_assignment")
        self.taxi = taxi  # dict: taxi id -> Taxi
        self.passenger = passenger  # dict: passenger id -> Passenger
        self.distMatrix = distMatrix  # distMatrix[o][d]: travel time (s) from zone o to zone d
        self.M = {DEFAULT_M}  # big-M constant (no constraint of yours can use it)
        # fixed: the only variables; your code cannot add variables or constraints
        self.y = self.model.addVars(
            self.taxi.keys(), self.passenger.keys(), vtype=gb.GRB.BINARY, name="y"
        )
        # fixed: each passenger is assigned to exactly one taxi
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


# The waiting time of a passenger, as the authors' release words it (issue 14; the same
# max(arrival - request, 0) is the paper's W3 goal, appendix "Harmony search prompt instruction",
# and the release's c3, docs/paper-semantics.md "Level 1 and level 2 as released"), with its
# valid example `y[v,p] * max(param1 - param2, 0)` (paper, appendix "Gurobi format restriction":
# "Use sum()/max()/abs() when working with parameters").
_WAITING_RULE = """\
   - The waiting time of a passenger is max(taxi_arrival - passenger_time, 0). If taxi v picks \
passenger p up first, taxi_arrival = self.taxi[v].arrival_time + \
self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] and passenger_time = \
self.passenger[p].arrTime. Both are parameters, so use max(): valid: \
y[v,p] * max(param1 - param2, 0)."""
# No constraint can be added (allow-list), so a big-M formulation has nowhere to go: a penalty
# is a weighted cost term over parameters.
_PENALTY_RULE = """\
   - A penalty is a cost term y[v,p] * (a parameter), weighted like any cost: for example \
y[v,p] * (1 if self.taxi[v].arrival_time > self.passenger[p].arrTime else 0) penalises a taxi \
that is still busy at the request. No big-M: there are no constraints to put self.M in.
   - v and p are ids: for v in self.taxi, for p in self.passenger (or self.taxi[v].id); \
self.y[v, p], self.taxi[v] and self.passenger[p] are indexed by ids. .index is a position in \
the batch, never a key."""


def _entries(entries: tuple[al.Allowed, ...], sep: str = "; ") -> str:
    return sep.join(e.meaning for e in al.shown(entries))


def may_write_section() -> str:
    """What the checker accepts and refuses, generated from the allow-list (P_restriction)."""
    lim = al.DEFAULT_LIMITS
    builtins = al.shown(al.BUILTIN_MEMBERS)
    plain = ", ".join(b.name for b in builtins if b.meaning == b.name)
    special = "; ".join(b.meaning for b in builtins if b.meaning != b.name)
    names = ", ".join(f"{m.name} ({m.meaning})" for m in al.shown(al.MODULES))
    lines = [
        "What you may write (the checker refuses everything else):",
        f"- Names available without any import (import nothing): {names}.",
        "- Model elements: " + _entries(al.SELF_MEMBERS) + ".",
        "- self.taxi[v] has " + _fields(al.TAXI_MEMBERS) + ".",
        "- self.passenger[p] has " + _fields(al.PASSENGER_MEMBERS) + ".",
        "- Model call: " + _entries(al.MODEL_MEMBERS) + ".",
        "- gurobipy: " + _entries(al.GUROBI_MEMBERS) + ": " + _entries(al.GRB_MEMBERS, ", ") + ".",
        "- math: " + _entries(al.MATH_MEMBERS) + ".",
        f"- Builtins: {special}; also {plain}.",
        "- Methods: " + _entries(al.METHOD_MEMBERS) + ".",
        "- Constructs: " + _entries(al.CONSTRUCTS) + ".",
        f"- Limits: {lim.max_source_chars} characters of code, {lim.max_iterations} loop "
        f"iterations, {lim.max_terms} objective terms, {lim.max_seconds:g} s to build; powers of "
        f"an expression with variables up to {al.MAX_POWER}.",
        "What you must not write:",
    ]
    lines += [f"- {f.name}: {f.reason}." for f in al.FORBIDDEN]
    return "\n".join(lines)


def restriction_block() -> str:
    """P_restriction: admissible components, expression rules, what the checker accepts and
    refuses (generated from the allow-list), and the generation protocol."""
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
3. Waiting times, penalties and keys:
{_WAITING_RULE}
{_PENALTY_RULE}

{may_write_section()}

Generation protocol. Use this template for a valid objective:
```python
{_TEMPLATE}
```"""


#: The model block's addendum under level 1 in rounds (`dispatch.rounds`; the `best` preset):
#: shown to an LLM just before P_dyn.
ROUNDS_MODEL_NOTE = """How this objective is solved (level 1 in rounds):
- The solver minimises your objective exactly, then gives every taxi the one passenger of its
  assignment with the lowest linear cost, moves that taxi to the passenger's destination, and
  solves your objective again for the passengers left, until every passenger has a taxi.
- So `self.taxi[v].start_pos` and `self.taxi[v].arrival_time` are where and when taxi v really
  is free: after the passengers it already took in this decision step (its planned route end).
  `self.taxi[v].arrival_time + self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin]`
  is when it would reach p, and `max(that, self.passenger[p].arrTime) + self.distMatrix[
  self.passenger[p].origin][self.passenger[p].destination]` is when it would be free again:
  terms in these times price a taxi's chain of passengers.
- A term that compares passengers (costs that differ between passengers of the same taxi)
  decides which passenger a taxi takes first; a load term only spreads one round's passengers."""


def rounds_block() -> str:
    """How a level-1 objective is solved in rounds (`ROUNDS_MODEL_NOTE`)."""
    return ROUNDS_MODEL_NOTE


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
        f"free now): {_members('taxi', 'self.taxi[v]')}",
        csv_header("taxi"),
    ]
    lines += [csv_row("taxi", v) for v in vehicles]
    ahead = (
        " A request time later than t is a request announced in advance."
        if any(q.time > state.time for q in requests)
        else ""
    )
    lines += [
        "",
        f"Passengers to assign now ({len(requests)}: {n_new} new, {n_re} assigned earlier whose "
        f"pickup has not started and are re-planned): {_members('passenger', 'self.passenger[p]')}"
        f".{ahead}",
        csv_header("passenger"),
    ]
    lines += [csv_row("passenger", q) for q in requests]
    return "\n".join(lines)


def _members(record: Record, prefix: str) -> str:
    """`self.taxi[v].start_pos, self.taxi[v].arrival_time`: a record's data fields (its CSV
    columns but the id)."""
    return ", ".join(f"{prefix}.{f.name}" for f in fields_of(record) if f.name != "id")


def fitness_text(parent: ParentInfo) -> str:
    """The parent's fitness with its unit and scale, e.g. "total passenger wait 11420 s over 65
    passengers (mean 2.93 min); lower is better"."""
    if parent.fitness is None:
        return "unknown (not evaluated); lower is better"
    total = f"total passenger wait {parent.fitness:.0f} s"
    n, mean = parent.n_passengers, parent.mean_wait_min
    if mean is None and n:
        mean = parent.fitness / n / 60.0
    over = f" over {n} passengers" if n else ""
    scale = f" (mean {mean:.2f} min)" if mean is not None else ""
    return f"{total}{over}{scale}; lower is better"


def _parent_step(st: ParentStep, previous: ParentStep | None) -> str:
    head = f"### Step {st.step} (t = {st.time} s): "
    if st.ok:
        head += "accepted"
    else:
        reason = " ".join(st.message.split()) or "refused"
        if len(reason) > 300:
            reason = reason[:297] + "..."
        head += f"refused ({reason}); the default objective was used instead"
    if st.code is None:
        return head + "\n(no objective code could be read from the answer)"
    desc = f"\nDescription: {st.description.strip()}" if st.description.strip() else ""
    if previous is not None and previous.code is not None and previous.code == st.code:
        return head + f"\nThe same objective as at step {previous.step}."
    return f"{head}{desc}\n```python\n{st.code.strip()}\n```"


def parent_block(parent: ParentInfo, token_budget: int = PARENT_TOKEN_BUDGET) -> str:
    """The parent individual as TokenSelect keeps it: its fitness (total wait in seconds, over
    how many passengers, the mean in minutes) and its objective with the checker's verdict at
    every step it queried. Beyond `token_budget` (estimated tokens) the oldest steps are dropped,
    with a note saying so; the newest step is always shown."""
    head = [
        _heading("parent", "Parent objective from the previous run"),
        f"Fitness of the parent: {fitness_text(parent)}.",
    ]
    if not parent.steps:
        desc = parent.description.strip() or "(no description)"
        code = parent.code.strip()
        return "\n".join([*head, f"Description: {desc}", f"```python\n{code}\n```"])
    steps = sorted(parent.steps, key=lambda st: st.step)
    parts = [_parent_step(st, steps[i - 1] if i else None) for i, st in enumerate(steps)]
    # Dropping a step may leave its successor pointing at it ("the same objective as at step
    # k"): re-render the first kept step in full.
    first = 0
    while True:
        kept = [_parent_step(steps[first], None), *parts[first + 1 :]]
        dropped = (
            f"(steps {steps[0].step}..{steps[first - 1].step} of the parent omitted to stay "
            f"within about {token_budget} tokens)"
            if first > 1
            else f"(step {steps[0].step} of the parent omitted to stay within about "
            f"{token_budget} tokens)"
            if first == 1
            else ""
        )
        intro = (
            "Its objective and the checker's verdict at each decision step"
            + (f" {dropped}" if dropped else "")
            + ":"
        )
        text = "\n".join([*head, intro, *kept])
        if estimate_tokens(text) <= token_budget or first == len(steps) - 1:
            return text
        first += 1


def feedback_block(feedback: str | Feedback) -> str:
    """The checker's verdict on the previous step's answer, when that answer was refused, with
    the lines it names quoted from the refused code."""
    fb = feedback if isinstance(feedback, Feedback) else Feedback(feedback)
    where = f"line {fb.line}: " if fb.line is not None else ""
    lines = [
        _heading("feedback", "Verdict on your previous answer"),
        "Your objective at the previous decision step was rejected, and the default objective "
        "was used instead. The checker said:",
        f"{where}{fb.message.strip()}",
    ]
    quoted = quote_lines(fb.code, fb.line) if fb.code is not None else ""
    if quoted:
        lines += ["The rejected code there (line numbers of your obj_code):", quoted]
    lines.append("Do not repeat this error.")
    return "\n".join(lines)


def quote_lines(code: str, line: int | None, context: int = FEEDBACK_CONTEXT_LINES) -> str:
    """Lines `line - context .. line + context` of `code`, numbered, `line` marked with `>`;
    empty when `line` is None or outside the code."""
    rows = code.splitlines()
    if line is None or not 1 <= line <= len(rows):
        return ""
    lo, hi = max(1, line - context), min(len(rows), line + context)
    width = len(str(hi))
    return "\n".join(
        f"{'>' if k == line else ' '} {str(k).rjust(width)} | {rows[k - 1]}"
        for k in range(lo, hi + 1)
    )


W1_INSTRUCTION = "Please generate a new objective for first-level assignment model."

# The paper's instruction blocks (appendix "Harmony search prompt instruction"), with the
# concrete words of the authors' release that the paper paraphrases restored (issue 14): "utilize
# idle taxis more" in W2 (b) and W3 (c) (the paper's "adaptive taxi utilization coefficients";
# its EoH setup asks for "balanced and efficient taxi utilization", section "Baselines"), and
# W3's "current and potential future taxi arrival time" (the paper's "joint current/future state
# consideration"; under the released semantics a busy taxi's arrival_time is when it becomes free,
# docs/paper-semantics.md "The loop").
W2_INSTRUCTIONS = (
    "Temporal alignment: Incorporate taxi-passenger arrival time coordination.",
    "Resource weighting: Adaptive taxi utilization coefficients; utilize idle taxis more.",
    "Structural preservation: Maintain 50% legacy objective components.",
)

W3_INSTRUCTIONS = (
    "Emphasis on goals: design first-level decisions y[v,p] that minimize the expected "
    "second-level waiting: min sum_p E[ max(DP_p^(2nd) - t_p^arr, 0) | y[v,p] ], where "
    "DP_p^(2nd) is the time the second-level route picks passenger p up and t_p^arr its "
    "request time.",
    "Multi-horizon optimization: Joint current/future state consideration: the current and "
    "potential future taxi arrival time (a busy taxi becomes free at its arrival_time).",
    "Dynamic weight adaptation: Time-varying priority coefficients; utilize idle taxis more.",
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


def _names() -> str:
    names = [m.name for m in al.shown(al.MODULES)]
    return ", ".join(names[:-1]) + " and " + names[-1]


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
written as \\n). Do not import anything: {_names()} are already available. Define no other \
function (no def, class or lambda inside or outside it). The only model call is \
self.model.setObjective(objective, gb.GRB.MINIMIZE), at the end: no new variables, constraints \
or solver settings."""
