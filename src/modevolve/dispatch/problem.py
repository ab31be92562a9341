"""One decision step's level-1 data as arrays (taxis x passengers), built from a PlanningState."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from operator import attrgetter

import numpy as np

from modevolve.objective_code.vectorize_step import StepProblem
from modevolve.sim.state import Fleet, PlanningState, RequestArrays


@dataclass(frozen=True, eq=False)
class AssignmentProblem(StepProblem):
    """Taxis (rows) and passengers (columns) of one step, zones as indices into `tt`.

    `start`/`available` are each taxi's start zone index and available time (the paper's
    `self.taxi[v].start_pos` / `.arrival_time`); `origin`/`destination`/`request` the passengers'
    (`self.passenger[p].origin` / `.destination` / `.arrTime`); `objective_code/step_fields.py`
    names each value in every shape of a step. Ids keep the caller's labels.
    The step's fields are `StepProblem`'s (what the vectorising compiler reads), then `time`
    and `previous_zone`: per passenger, the zone index of the taxi the previous decision gave
    it, as it stood then (-1: none; `PlanningState.previous_zones`), and `previous_taxi` that
    taxi's row (-1: none or gone): a warm start for level 1 that no optimal value depends on.
    """

    time: int = 0
    previous_zone: np.ndarray | None = None
    previous_taxi: np.ndarray | None = None

    @classmethod
    def from_state(cls, state: PlanningState) -> AssignmentProblem:
        fleet = state.vehicles
        if isinstance(fleet, Fleet):
            return cls._from_fleet(state, fleet)
        idx = state.city.index
        vs = sorted(state.vehicles, key=lambda v: v.id)
        i64 = np.int64
        taxi_ids = np.array([v.id for v in vs], dtype=i64)
        start = np.array([idx[v.zone] for v in vs], dtype=i64)
        pas, previous = _step_passengers(state, taxi_ids)
        return cls(
            taxi_ids=taxi_ids,
            start=start,
            available=np.array([v.available for v in vs], dtype=i64),
            passenger_ids=pas[0],
            origin=pas[1],
            destination=pas[2],
            request=pas[3],
            tt=state.city.tt,
            zone_ids=state.city.zone_ids,
            time=state.time,
            previous_zone=previous[0],
            previous_taxi=previous[1],
        )

    @classmethod
    def _from_fleet(cls, state: PlanningState, fleet: Fleet) -> AssignmentProblem:
        """As `from_state`, reading the simulator's taxi arrays (no object per taxi)."""
        i64 = np.int64
        order = np.argsort(fleet.ids, kind="stable")
        taxi_ids = fleet.ids[order].astype(i64)
        start = _city_index(state, fleet)[fleet.zone[order]]
        pas, previous = _step_passengers(state, taxi_ids)
        return cls(
            taxi_ids=taxi_ids,
            start=start,
            available=fleet.available[order].astype(i64),
            passenger_ids=pas[0],
            origin=pas[1],
            destination=pas[2],
            request=pas[3],
            tt=state.city.tt,
            zone_ids=state.city.zone_ids,
            time=state.time,
            previous_zone=previous[0],
            previous_taxi=previous[1],
        )


def _step_passengers(
    state: PlanningState, taxi_ids: np.ndarray
) -> tuple[list[np.ndarray], tuple[np.ndarray | None, np.ndarray | None]]:
    """The step's passenger columns (`_passengers`) and warm start (`_previous_zone`,
    `_previous_taxi`), from the simulator's arrays where it gave them."""
    given = state.arrays()
    if given is not None:
        return _given_passengers(given, taxi_ids)
    pas = _passengers(state)
    return pas, (_previous_zone(state, pas[0]), _previous_taxi(state, pas[0], taxi_ids))


def _passengers(state: PlanningState) -> list[np.ndarray]:
    """The ids, origin and destination zone indices and request times of the step's requests,
    by (request time, id). The simulator hands them over in that order already: then no sort."""
    zone = state.city.index.__getitem__
    qs = state.requests

    def column(values: Iterator[int]) -> np.ndarray:
        return np.fromiter(values, dtype=np.int64, count=len(qs))

    cols = [
        column(map(attrgetter("id"), qs)),
        column(map(zone, map(attrgetter("origin"), qs))),
        column(map(zone, map(attrgetter("destination"), qs))),
        column(map(attrgetter("time"), qs)),
    ]
    if _in_order(cols[3], cols[0]):
        return cols
    order = np.lexsort((cols[0], cols[3]))
    return [c[order] for c in cols]


def _given_passengers(
    given: RequestArrays, taxi_ids: np.ndarray
) -> tuple[list[np.ndarray], tuple[np.ndarray | None, np.ndarray | None]]:
    """`_passengers`, `_previous_zone` and `_previous_taxi` read off the simulator's arrays
    (a passenger that was planned before has a taxi id >= 0)."""
    cols = [given.ids, given.origin, given.destination, given.time]
    zone, taxi = given.previous_zone, given.previous_taxi
    if not _in_order(cols[3], cols[0]):
        order = np.lexsort((cols[0], cols[3]))
        cols, zone, taxi = [c[order] for c in cols], zone[order], taxi[order]
    some = bool((taxi >= 0).any())
    return cols, (zone if some else None, _taxi_rows(taxi, taxi_ids) if some else None)


def _in_order(times: np.ndarray, ids: np.ndarray) -> bool:
    """Whether the requests are in (request time, id) order."""
    later = (times[1:] > times[:-1]) | ((times[1:] == times[:-1]) & (ids[1:] > ids[:-1]))
    return bool(later.all())


def _previous_zone(state: PlanningState, pids: np.ndarray) -> np.ndarray | None:
    """Per passenger (of `pids`) the zone index `state.previous_zones` names, -1 where none;
    None without any."""
    if not state.previous_zones:
        return None
    idx, prev = state.city.index, state.previous_zones
    zones = map(prev.get, pids.tolist(), itertools.repeat(-1))
    return np.fromiter(map(idx.get, zones, itertools.repeat(-1)), dtype=np.int64, count=pids.size)


def _previous_taxi(
    state: PlanningState, pids: np.ndarray, taxi_ids: np.ndarray
) -> np.ndarray | None:
    """Per passenger (of `pids`) the row (in `taxi_ids`, sorted) of the taxi
    `state.previous_taxis` names, -1 where none; None without any."""
    if not state.previous_taxis or not taxi_ids.size:
        return None
    prev = state.previous_taxis
    vids = np.fromiter(
        map(prev.get, pids.tolist(), itertools.repeat(-1)), dtype=np.int64, count=pids.size
    )
    return _taxi_rows(vids, taxi_ids)


def _taxi_rows(vids: np.ndarray, taxi_ids: np.ndarray) -> np.ndarray | None:
    """Each taxi id's row in `taxi_ids` (sorted), -1 for none or a taxi not among them."""
    if not taxi_ids.size:
        return None
    rows = np.minimum(np.searchsorted(taxi_ids, vids), taxi_ids.size - 1)
    return np.where((vids >= 0) & (taxi_ids[rows] == vids), rows, -1)


def _city_index(state: PlanningState, fleet: Fleet) -> np.ndarray:
    """Each of the fleet's zone positions as an index into the city's zones."""
    if fleet.zone_ids == state.city.zone_ids:
        return np.arange(len(fleet.zone_ids), dtype=np.int64)
    idx = state.city.index
    return np.array([idx[z] for z in fleet.zone_ids], dtype=np.int64)
