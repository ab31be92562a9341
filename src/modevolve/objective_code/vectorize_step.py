"""One decision step as flat arrays for the vectorising compiler, and id -> position lookups."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modevolve.objective_code.context import DEFAULT_M, ObjectiveContext, ZoneMatrix
from modevolve.objective_code.vectorize_values import NotVectorizable


class StepCounts:
    """`n_taxis` and `n_passengers` of a step that has `taxi_ids` and `passenger_ids`."""

    @property
    def n_taxis(self) -> int:
        """Number of taxis (the rows of y)."""
        return len(self.taxi_ids)

    @property
    def n_passengers(self) -> int:
        """Number of passengers (the columns of y)."""
        return len(self.passenger_ids)

    # what the counts read: fields of the dataclasses below
    taxi_ids: np.ndarray
    passenger_ids: np.ndarray


@dataclass(frozen=True, eq=False)
class StepProblem(StepCounts):
    """What `StepArrays.from_problem` reads: the fields of a `dispatch.problem.AssignmentProblem`,
    which extends this class (zones as indices into `zone_ids` and `tt`)."""

    taxi_ids: np.ndarray
    start: np.ndarray
    available: np.ndarray
    passenger_ids: np.ndarray
    origin: np.ndarray
    destination: np.ndarray
    request: np.ndarray
    tt: np.ndarray
    zone_ids: tuple[int, ...]


class Index:
    """Positions of keys (unique numbers) in an array: a direct table for small integer ranges,
    else a sorted search. `find(q)` gives (positions, found) for an array of queries."""

    def __init__(self, keys: np.ndarray, identity: np.ndarray | None = None) -> None:
        self.keys = keys
        n = len(keys)
        self.identity = np.arange(n) if identity is None else identity
        self.lut: np.ndarray | None = None
        self.lo = 0
        self.unique = True
        k = np.asarray(keys)
        ints = k.dtype.kind in "iub" or (k.dtype.kind == "f" and bool(np.all(k == np.round(k))))
        if n and ints:
            ki = k.astype(np.int64)
            lo, hi = int(ki.min()), int(ki.max())
            if hi - lo < 4 * n + 1024:
                lut = np.full(hi - lo + 1, -1, dtype=np.int64)
                lut[ki - lo] = np.arange(n)
                self.unique = int((lut >= 0).sum()) == n
                self.lut, self.lo = lut, lo
                return
        self.order = np.argsort(k, kind="stable")
        self.sorted = k[self.order].astype(np.float64)
        self.unique = bool(np.all(np.diff(self.sorted) != 0)) if n > 1 else True

    def find(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if q is self.keys:
            return self.identity, np.ones(len(q), dtype=bool)
        n = len(self.keys)
        if n == 0:
            return np.zeros(q.shape, np.int64), np.zeros(q.shape, bool)
        if self.lut is not None:
            if q.dtype.kind in "iub":
                qi = q.astype(np.int64) - self.lo
                ok = (qi >= 0) & (qi < len(self.lut))
            else:
                qf = np.asarray(q, np.float64)
                ok = np.isfinite(qf) & (qf == np.round(qf))
                qi = np.where(ok, qf, self.lo).astype(np.int64) - self.lo
                ok &= (qi >= 0) & (qi < len(self.lut))
            pos = self.lut[np.where(ok, qi, 0)]
            found = ok & (pos >= 0)
            pos = np.where(found, pos, 0)
        else:
            qf = np.asarray(q, np.float64)
            i = np.clip(np.searchsorted(self.sorted, qf), 0, n - 1)
            found = self.sorted[i] == qf
            pos = np.where(found, self.order[i], 0)
        if pos.ndim == 1 and len(pos) == n and found.all() and np.array_equal(pos, self.identity):
            return self.identity, found
        return pos, found


@dataclass(frozen=True, eq=False)
class StepArrays(StepCounts):
    """The arrays `self` stands for: taxis (ids, start zone ids, available times), passengers
    (ids, origin and destination zone ids, request times), the travel-time matrix indexed by zone
    position with its zone ids, and M."""

    taxi_ids: np.ndarray
    taxi_start: np.ndarray
    taxi_arrival: np.ndarray
    passenger_ids: np.ndarray
    passenger_origin: np.ndarray
    passenger_destination: np.ndarray
    passenger_time: np.ndarray
    zone_ids: np.ndarray
    tt: np.ndarray
    M: float = DEFAULT_M
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    def index(self, name: str) -> Index:
        """Lookups by taxi id, passenger id and zone id (built once per step)."""
        idx = self._cache.get(name)
        if idx is None:
            keys = {"taxi": self.taxi_ids, "passenger": self.passenger_ids, "zone": self.zone_ids}
            idx = Index(keys[name])
            self._cache[name] = idx
        return idx

    @classmethod
    def from_problem(cls, problem: StepProblem, M: float = DEFAULT_M) -> StepArrays:
        """From a `dispatch.problem.AssignmentProblem` (zone indices become zone ids)."""
        z = np.asarray(problem.zone_ids, dtype=np.int64)
        return cls(
            np.asarray(problem.taxi_ids, np.int64),
            z[np.asarray(problem.start, np.int64)],
            np.asarray(problem.available, np.float64),
            np.asarray(problem.passenger_ids, np.int64),
            z[np.asarray(problem.origin, np.int64)],
            z[np.asarray(problem.destination, np.int64)],
            np.asarray(problem.request, np.float64),
            z,
            np.asarray(problem.tt, np.float64),
            M,
        )

    @classmethod
    def from_context(cls, context: ObjectiveContext) -> StepArrays:
        taxis, passengers = context.taxis, context.passengers
        zone_ids, tt = _zone_arrays(context.distMatrix)
        return cls(
            np.array([t.id for t in taxis], np.int64),
            np.array([t.start_pos for t in taxis], np.int64),
            np.array([t.arrival_time for t in taxis], np.float64),
            np.array([p.id for p in passengers], np.int64),
            np.array([p.origin for p in passengers], np.int64),
            np.array([p.destination for p in passengers], np.int64),
            np.array([p.arrTime for p in passengers], np.float64),
            zone_ids,
            tt,
            context.M,
        )


_ZONE_CACHE: OrderedDict[int, tuple[Any, np.ndarray, np.ndarray]] = OrderedDict()


def _zone_arrays(dm: Any) -> tuple[np.ndarray, np.ndarray]:
    """Zone ids and the matrix of a (read-only) ZoneMatrix, cached by identity (a few kept)."""
    hit = _ZONE_CACHE.get(id(dm))
    if hit is not None and hit[0] is dm:
        _ZONE_CACHE.move_to_end(id(dm))
        return hit[1], hit[2]
    zones = list(dm.keys())
    zone_ids = np.array(zones, dtype=np.int64)
    try:
        rows = [dm[o] for o in zones]
        if all(list(row.keys()) == zones for row in rows):  # rows in zone order: no lookups
            tt = np.array([list(row.values()) for row in rows], dtype=np.float64)
        else:
            tt = np.array([[row[d] for d in zones] for row in rows], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise NotVectorizable("the travel-time matrix is not square over its zones") from None
    if isinstance(dm, ZoneMatrix):
        _ZONE_CACHE[id(dm)] = (dm, zone_ids, tt)
        while len(_ZONE_CACHE) > 8:
            _ZONE_CACHE.popitem(last=False)
    return zone_ids, tt
