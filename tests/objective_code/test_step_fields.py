"""The step's field table (`objective_code/step_fields.py`) against every shape of a step: the
simulator's state, the level-1 arrays, the compiler's arrays, the LLM's records and its prompt."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from modevolve.dispatch.problem import AssignmentProblem
from modevolve.objective_code import allowlist as al
from modevolve.objective_code import parse_code
from modevolve.objective_code.context import ObjectiveContext, PassengerInfo, TaxiInfo
from modevolve.objective_code.step_fields import (
    ARRAY_OF,
    STEP_FIELDS,
    StepField,
    csv_header,
    fields_of,
)
from modevolve.objective_code.vectorize import StepArrays, vectorize
from modevolve.prompts import state_at_step
from modevolve.prompts.blocks import dyn_block
from modevolve.scenarios import suite_scenario
from modevolve.sim import PlanningState


@pytest.fixture(scope="module")
def state() -> PlanningState:
    return state_at_step(suite_scenario("nyc", "S2"), 1)


def _names(record: str) -> list[str]:
    return [f.name for f in STEP_FIELDS if f.record == record]


def test_table_names_are_unique_per_shape() -> None:
    for attr in ("problem", "array"):
        values = [getattr(f, attr) for f in STEP_FIELDS]
        assert len(set(values)) == len(values), attr
    for record in ("taxi", "passenger"):
        for attr in ("name", "state", "column"):
            values = [getattr(f, attr) for f in fields_of(record)]
            assert len(set(values)) == len(values), (record, attr)
    assert set(ARRAY_OF.values()) == {f.array for f in STEP_FIELDS}


def test_records_and_allow_list_have_the_table_fields() -> None:
    assert [f.name for f in fields(TaxiInfo)] == [*_names("taxi"), "index"]
    assert [f.name for f in fields(PassengerInfo)] == [*_names("passenger"), "index"]
    for members, record in ((al.TAXI_MEMBERS, "taxi"), (al.PASSENGER_MEMBERS, "passenger")):
        meanings = {m.name: m.meaning for m in members}
        assert set(meanings) == {*_names(record), "index"}
        assert all(meanings[f.name] == f.meaning for f in fields_of(record))


def test_arrays_have_the_table_fields() -> None:
    problem = {f.name for f in fields(AssignmentProblem)}
    # `previous_zone`, `previous_taxi`: level 1's warm start, never fields objective code reads
    hints = {"previous_zone", "previous_taxi"}
    assert problem == {f.problem for f in STEP_FIELDS} | {"tt", "zone_ids", "time"} | hints
    arrays = {f.name for f in fields(StepArrays)}
    assert arrays == {f.array for f in STEP_FIELDS} | {"zone_ids", "tt", "M", "_cache"}


def _expected(f: StepField, state: PlanningState) -> list[object]:
    """The field's values in the state, in the problem's order (taxis by id, passengers by
    request time then id)."""
    items = (
        sorted(state.vehicles, key=lambda v: v.id)
        if f.record == "taxi"
        else sorted(state.requests, key=lambda q: (q.time, q.id))
    )
    return [getattr(item, f.state) for item in items]


def test_every_shape_holds_the_state_values(state: PlanningState) -> None:
    problem = AssignmentProblem.from_state(state)
    context = ObjectiveContext.from_problem(problem)
    shapes = {"problem": StepArrays.from_problem(problem)}
    shapes["context"] = StepArrays.from_context(context)
    zone_ids = np.asarray(problem.zone_ids)
    for f in STEP_FIELDS:
        want = _expected(f, state)
        got = np.asarray(getattr(problem, f.problem))
        assert list(zone_ids[got] if f.zone else got) == want, f.name
        records = context.taxis if f.record == "taxi" else context.passengers
        assert [getattr(r, f.name) for r in records] == want, f.name
        for label, step in shapes.items():
            arr = getattr(step, f.array)
            assert arr.dtype == f.dtype and list(arr) == want, (label, f.name)


@pytest.mark.parametrize("f", STEP_FIELDS, ids=lambda f: f"{f.record}.{f.name}")
def test_the_vectoriser_reads_each_field(f: StepField, state: PlanningState) -> None:
    record = "self.taxi[v]" if f.record == "taxi" else "self.passenger[p]"
    code = (
        "def dynamic_obj_func(self):\n"
        f"    cost = gb.quicksum(self.y[v, p] * {record}.{f.name} "
        "for v in self.taxi for p in self.passenger)\n"
        "    self.model.setObjective(cost, gb.GRB.MINIMIZE)\n"
    )
    step = StepArrays.from_problem(AssignmentProblem.from_state(state))
    linear = np.asarray(vectorize(parse_code(code), step).linear, dtype=float)
    values = np.asarray(_expected(f, state), dtype=float)
    nv, npas = step.n_taxis, step.n_passengers
    want = np.repeat(values, npas) if f.record == "taxi" else np.tile(values, nv)
    assert np.array_equal(linear.ravel(), want)


def test_the_prompt_csv_has_the_table_columns(state: PlanningState) -> None:
    lines = dyn_block(state).splitlines()
    for record, items in (("taxi", state.vehicles), ("passenger", state.requests)):
        header = lines.index(csv_header(record))
        rows = [line.split(",") for line in lines[header + 1 : header + 1 + len(items)]]
        by_id = {int(row[0]): row for row in rows}
        for item in items:
            assert by_id[item.id] == [str(getattr(item, f.state)) for f in fields_of(record)]
