"""The fields of one decision step's taxis and passengers, declared once.

A value has one row here and a name in each shape of the step: the simulator's `PlanningState`
(`VehicleView` / `Request`), the level-1 arrays (`dispatch.problem.AssignmentProblem`, zones as
indices into the city), the compiler's arrays (`vectorize_step.StepArrays`, zones as ids) and
the records the LLM reads (`self.taxi[v]` / `self.passenger[p]`, `context.TaxiInfo` /
`PassengerInfo`, zones as ids). The allow-list's record members, the vectoriser's name map and
the prompt's CSV headers are built from this table; tests/objective_code/test_step_fields.py
checks the records, the arrays and the conversions between them against it. Step-wide values
(`self.distMatrix`: `tt` with `zone_ids`; `self.M`) are not per record and not listed here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Record = Literal["taxi", "passenger"]


@dataclass(frozen=True)
class StepField:
    """One value of a taxi or a passenger under each of its names.

    `name`: the LLM's attribute (`self.taxi[v].arrival_time`); `state`: the attribute of the
    simulator's `VehicleView` / `Request`; `problem`: the `AssignmentProblem` array; `array`:
    the `StepArrays` array, of `dtype`; `zone`: a zone (an index into the city in the problem, a
    zone id everywhere else); `column`: its header in the prompt's live-state CSV; `meaning`:
    what the allow-list tells the LLM it is.
    """

    record: Record
    name: str
    state: str
    problem: str
    array: str
    dtype: type[np.generic]
    zone: bool
    column: str
    meaning: str


#: Every field, taxis then passengers, each in the order of its records and CSV columns (the id
#: first; the allow-list names the id after the data fields).
STEP_FIELDS: tuple[StepField, ...] = (
    StepField(
        "taxi", "id", "id", "taxi_ids", "taxi_ids", np.int64, False, "taxi_id",
        "the taxi id, the key v of self.taxi[v] and self.y[v, p]",
    ),
    StepField(
        "taxi", "start_pos", "zone", "start", "taxi_start", np.int64, True, "start_pos",
        "zone id where the taxi becomes free: its zone, or the drop-off zone of its trip",
    ),
    StepField(
        "taxi", "arrival_time", "available", "available", "taxi_arrival", np.float64, False,
        "arrival_time", "time in seconds at which the taxi becomes free at start_pos",
    ),
    StepField(
        "passenger", "id", "id", "passenger_ids", "passenger_ids", np.int64, False,
        "passenger_id", "the passenger id, the key p of self.passenger[p] and self.y[v, p]",
    ),
    StepField(
        "passenger", "origin", "origin", "origin", "passenger_origin", np.int64, True, "origin",
        "pickup zone id",
    ),
    StepField(
        "passenger", "destination", "destination", "destination", "passenger_destination",
        np.int64, True, "destination", "drop-off zone id",
    ),
    StepField(
        "passenger", "arrTime", "time", "request", "passenger_time", np.float64, False,
        "arrTime", "request time in seconds",
    ),
)  # fmt: skip


def fields_of(record: Record) -> tuple[StepField, ...]:
    """The fields of a taxi or of a passenger, in table order."""
    return tuple(f for f in STEP_FIELDS if f.record == record)


#: (record, the LLM's name) -> the `StepArrays` array (the vectoriser's name map).
ARRAY_OF: dict[tuple[str, str], str] = {(f.record, f.name): f.array for f in STEP_FIELDS}


def csv_header(record: Record) -> str:
    """The header of the prompt's CSV of taxis or passengers."""
    return ",".join(f.column for f in fields_of(record))


def csv_row(record: Record, item: object) -> str:
    """One `VehicleView` or `Request` as a row under `csv_header(record)` (zone ids as they are)."""
    return ",".join(str(getattr(item, f.state)) for f in fields_of(record))
