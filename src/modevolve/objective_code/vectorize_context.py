"""The state one vectorisation shares between its translators (see `vectorize.py`).

`VectorizeContext` holds what is fixed for one program over one step (the checked program, the
step's arrays, the dimensions, the lookups, the caches and what the run collects); its `frame`
is what the evaluation moves through (the names bound, the mask of the iterations that run, the
loops and generators being evaluated). Each translator (`vectorize_ops.Ops`,
`vectorize_dicts.Dicts`, `vectorize_calls.Calls`, `vectorize_exprs.Exprs`,
`vectorize.Statements`) takes the context and the translators below it explicitly; the mask
algebra (`vectorize_conds`) is plain functions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from modevolve.objective_code.check import CheckedProgram
from modevolve.objective_code.vectorize_step import Index, StepArrays
from modevolve.objective_code.vectorize_values import Space


@dataclass(slots=True, eq=False)
class Frame:
    """Where the evaluation is: saved and restored around branches and generators."""

    #: Local names -> their symbolic values.
    env: dict[str, Any] = field(default_factory=dict)
    #: True, or the boolean `Arr` of the loop iterations that run the current statement.
    mask: Any = True
    #: Dimensions of the `for` loops being evaluated.
    loops: list[int] = field(default_factory=list)
    #: Dimensions of the loops and generators being evaluated.
    scope: list[int] = field(default_factory=list)


@dataclass(frozen=True, slots=True, eq=False)
class VectorizeContext:
    """One evaluation of a checked program over one step."""

    checked: CheckedProgram
    arrays: StepArrays
    space: Space
    taxi_index: Index
    passenger_index: Index
    zone_index: Index
    frame: Frame = field(default_factory=Frame)
    #: Lists created inside loops -> the dimensions they are one list per iteration of.
    list_owner: dict[int, tuple[int, ...]] = field(default_factory=dict)
    #: setObjective calls: (expression, sense, line).
    objectives: list[tuple[Any, int, int]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: Lookups and gathers keyed by the ids of their arrays; `keep` holds those arrays alive.
    cache: dict[Any, Any] = field(default_factory=dict)
    keep: list[Any] = field(default_factory=list)
    #: `for` node id -> the names its body assigns.
    assigned_in: dict[int, set[str]] = field(default_factory=dict)

    @classmethod
    def build(cls, checked: CheckedProgram, arrays: StepArrays) -> VectorizeContext:
        space = Space(arrays.n_taxis, arrays.n_passengers)
        return cls(
            checked,
            arrays,
            space,
            Index(arrays.taxi_ids, space.taxi_range),
            Index(arrays.passenger_ids, space.passenger_range),
            arrays.index("zone"),
        )
