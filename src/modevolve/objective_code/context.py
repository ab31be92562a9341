"""What `self` means to an objective program: taxis, passengers, travel times, M and y."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

#: The default big-M constant (the paper's blueprint exposes `self.M`; 10**5 exceeds any
#: travel or waiting time in seconds in the shipped cities).
DEFAULT_M = 100_000


@dataclass(frozen=True, slots=True)
class TaxiInfo:
    """`self.taxi[v]`: start zone id, the time it becomes available, position in the batch."""

    id: int
    start_pos: int
    arrival_time: float
    index: int


@dataclass(frozen=True, slots=True)
class PassengerInfo:
    """`self.passenger[p]`: origin and destination zone ids, request time, position in batch."""

    id: int
    origin: int
    destination: int
    arrTime: float
    index: int


class ZoneMatrix(Mapping[int, Mapping[int, float]]):
    """Read-only `distMatrix[o][d]` by zone ids (also `[o, d]`); rows are read-only mappings."""

    __slots__ = ("_data", "_rows")

    def __init__(self, rows: Mapping[int, Mapping[int, float]]) -> None:
        self._rows: Mapping[int, Mapping[int, float]] = MappingProxyType(
            {int(o): MappingProxyType(dict(row)) for o, row in rows.items()}
        )
        self._data = self._rows

    @classmethod
    def from_matrix(
        cls, matrix: Any, zone_ids: Sequence[int], cast_int: bool = False
    ) -> ZoneMatrix:
        """From a square matrix indexed by zone position (numpy array or nested lists)."""
        conv = int if cast_int else _num
        rows = {
            int(o): {int(d): conv(matrix[i][j]) for j, d in enumerate(zone_ids)}
            for i, o in enumerate(zone_ids)
        }
        return cls(rows)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, tuple) and len(key) == 2:
            return self._rows[key[0]][key[1]]
        return self._rows[key]

    def __iter__(self) -> Iterator[int]:
        return iter(self._rows)

    def __len__(self) -> int:
        return len(self._rows)

    def __repr__(self) -> str:
        return f"ZoneMatrix({len(self)} zones)"


@dataclass(frozen=True, slots=True)
class ZoneState:
    """What a repositioning objective sees as `self` besides `distMatrix` (issue 24): per zone
    id the `forecast` (expected requests over the window), `idle` (movable taxis), `supply`
    (taxis counted there), `target` and `freed` (busy taxis dropping off there within the
    window); the decision `time`, the `window` (s) and the `shortfall` cost of an uncovered
    target unit. The mappings are read-only."""

    forecast: Mapping[int, float]
    idle: Mapping[int, int]
    supply: Mapping[int, int]
    target: Mapping[int, int]
    freed: Mapping[int, int]
    time: int
    window: int
    shortfall: float

    def __post_init__(self) -> None:
        for name in ("forecast", "idle", "supply", "target", "freed"):
            value = getattr(self, name)
            object.__setattr__(self, name, MappingProxyType({int(k): v for k, v in value.items()}))


@dataclass(frozen=True)
class ObjectiveContext:
    """One decision step as the blueprint's `self`.

    `y` maps (taxi id, passenger id) to a value: a number for numeric evaluation, a solver
    variable for compilation. It may be empty when only parameters are needed.
    """

    taxis: tuple[TaxiInfo, ...]
    passengers: tuple[PassengerInfo, ...]
    distMatrix: Mapping[int, Mapping[int, float]]
    M: float = DEFAULT_M
    y: Mapping[tuple[int, int], Any] = field(default_factory=dict)
    #: The zones of a repositioning step (`ZoneState`); None for an assignment step.
    zones: ZoneState | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.distMatrix, ZoneMatrix):
            object.__setattr__(self, "distMatrix", ZoneMatrix(self.distMatrix))
        if len({t.id for t in self.taxis}) != len(self.taxis):
            raise ValueError("taxi ids must be unique")
        if len({p.id for p in self.passengers}) != len(self.passengers):
            raise ValueError("passenger ids must be unique")

    @property
    def pairs(self) -> list[tuple[int, int]]:
        """Every (taxi id, passenger id) pair, taxis outer."""
        return [(t.id, p.id) for t in self.taxis for p in self.passengers]

    def with_y(self, y: Mapping[tuple[int, int], Any]) -> ObjectiveContext:
        """The same step with other values (or solver variables) for y."""
        return replace(self, y=y)

    @classmethod
    def build(
        cls,
        taxis: Iterable[tuple[int, int, float]],
        passengers: Iterable[tuple[int, int, int, float]],
        matrix: Any,
        zone_ids: Sequence[int],
        M: float = DEFAULT_M,
        y: Mapping[tuple[int, int], Any] | None = None,
        cast_int: bool = True,
    ) -> ObjectiveContext:
        """From (id, start zone, available) taxis, (id, origin, destination, time) passengers
        and a travel-time matrix indexed by zone position (`cast_int`: the paper's int seconds).
        """
        ts = tuple(TaxiInfo(int(i), int(z), _num(a), k) for k, (i, z, a) in enumerate(taxis))
        ps = tuple(
            PassengerInfo(int(i), int(o), int(d), _num(t), k)
            for k, (i, o, d, t) in enumerate(passengers)
        )
        dist = ZoneMatrix.from_matrix(matrix, zone_ids, cast_int=cast_int)
        return cls(ts, ps, dist, M, {} if y is None else y)

    @classmethod
    def from_problem(
        cls, problem: Any, y: Mapping[tuple[int, int], Any] | None = None, M: float = DEFAULT_M
    ) -> ObjectiveContext:
        """From a `modevolve.dispatch.problem.AssignmentProblem` (zone indices become zone ids)."""
        z = problem.zone_ids
        taxis = [
            (i, z[s], a)
            for i, s, a in zip(problem.taxi_ids, problem.start, problem.available, strict=True)
        ]
        passengers = [
            (i, z[o], z[d], t)
            for i, o, d, t in zip(
                problem.passenger_ids,
                problem.origin,
                problem.destination,
                problem.request,
                strict=True,
            )
        ]
        return cls.build(taxis, passengers, problem.tt, z, M=M, y=y, cast_int=False)

    @classmethod
    def from_scenario(
        cls,
        scenario: Any,
        before: float = 300,
        y: Mapping[tuple[int, int], Any] | None = None,
        M: float = DEFAULT_M,
    ) -> ObjectiveContext:
        """The first decision step of a scenario: requests with time < `before`, all vehicles,
        the city's int-cast travel times `city.tt` (as the paper's code uses them)."""
        city = scenario.city
        taxis = [(v.id, v.start, v.available) for v in scenario.vehicles]
        passengers = [
            (r.id, r.origin, r.destination, r.time) for r in scenario.requests if r.time < before
        ]
        return cls.build(taxis, passengers, city.tt, city.zone_ids, M=M, y=y, cast_int=True)


def _num(x: Any) -> float:
    """Keep integers integral (the paper's times are whole seconds)."""
    f = float(x)
    return int(f) if f.is_integer() else f


def probe_context(n_taxis: int = 3, n_passengers: int = 4) -> ObjectiveContext:
    """A small deterministic step for checking answers without a scenario (y left empty).

    Five zones (ids 101..105) with asymmetric travel times; some taxis are free before the
    requests and some after, so conditions on parameters take both branches.
    """
    zones = [101, 102, 103, 104, 105]
    matrix = [[0 if i == j else 60 * abs(i - j) + 7 * ((i * 3 + j) % 4) for j in range(5)]
              for i in range(5)]  # fmt: skip
    taxis = [(10 + k, zones[(2 * k) % 5], 40 * k) for k in range(n_taxis)]
    passengers = [
        (50 + k, zones[k % 5], zones[(k + 2) % 5], 25 * k + 5) for k in range(n_passengers)
    ]
    return ObjectiveContext.build(taxis, passengers, matrix, zones)
