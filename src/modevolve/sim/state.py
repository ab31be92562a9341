"""What a planner sees at a decision step, and what it answers (the planner interface)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, TypeGuard, get_args, overload, runtime_checkable

import numpy as np

from modevolve.cities import City
from modevolve.errors import DataError
from modevolve.scenarios import Request

#: How a run is simulated (`SimSettings`): the released code's clairvoyant batching (`paper`) or
#: requests known only from their request time (`online`); `docs/paper-semantics.md`.
Semantics = Literal["paper", "online"]
SEMANTICS: tuple[Semantics, ...] = get_args(Semantics)


def is_semantics(value: object) -> TypeGuard[Semantics]:
    """Whether `value` (a flag, a file's entry) names one of the `SEMANTICS`."""
    return value in SEMANTICS


def check_semantics(value: object) -> Semantics:
    """`value` as a `Semantics`; a `DataError` naming the allowed ones otherwise."""
    if not is_semantics(value):
        raise DataError(f"semantics must be one of {SEMANTICS}, got {value!r}")
    return value


@dataclass(frozen=True, slots=True)
class VehicleView:
    """A taxi as the planner sees it: where and when it can take a new passenger.

    An idle taxi is at its zone, available now; a busy taxi is at the destination of its task in
    execution, available at that task's planned drop-off (`docs/paper-semantics.md`, "The loop").
    A `repositioning` taxi (no passenger, driving empty to another zone) is at its move's target,
    available at its arrival there (`docs/repositioning.md`).
    """

    id: int
    zone: int
    available: int
    busy: bool
    executing: int | None = None
    repositioning: bool = False

    def idle_at(self, time: int) -> bool:
        """Free to be sent elsewhere at `time`: no passenger, no move, available."""
        return not self.busy and not self.repositioning and self.available <= time


@dataclass(frozen=True, eq=False)
class Fleet(Sequence[VehicleView]):
    """Every taxi of a decision step as arrays (the scenario's order), a sequence of `VehicleView`s
    made only when one is read: the simulator hands this over instead of one Python object per
    taxi per step, and level 1 reads the arrays (`AssignmentProblem.from_state`).

    `zone` holds indices into `zone_ids` (the city's zones); `available`/`busy`/`repositioning`
    as in `VehicleView` (`repositioning` None: no taxi is moving)."""

    ids: np.ndarray
    zone: np.ndarray
    available: np.ndarray
    busy: np.ndarray
    zone_ids: tuple[int, ...]
    repositioning: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.ids)

    @overload
    def __getitem__(self, i: int) -> VehicleView: ...

    @overload
    def __getitem__(self, i: slice) -> Sequence[VehicleView]: ...

    def __getitem__(self, i: int | slice) -> VehicleView | Sequence[VehicleView]:
        if isinstance(i, slice):
            return tuple(self._view(k) for k in range(len(self))[i])
        return self._view(range(len(self))[i])

    def __iter__(self) -> Iterator[VehicleView]:
        return (self._view(k) for k in range(len(self)))

    def __eq__(self, other: object) -> bool:
        """Equal to a `Fleet` or tuple of the same views, as a tuple of views would be."""
        if isinstance(other, Fleet):
            return tuple(self) == tuple(other)
        if isinstance(other, tuple):
            return tuple(self) == other
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable arrays: not hashable

    def _view(self, k: int) -> VehicleView:
        z = self.zone_ids[int(self.zone[k])]
        moving = self.repositioning is not None and bool(self.repositioning[k])
        return VehicleView(
            int(self.ids[k]), z, int(self.available[k]), bool(self.busy[k]), None, moving
        )


@dataclass(frozen=True, eq=False)
class RequestArrays:
    """The requests of a decision step as arrays, in the order of the tuple `requests` they
    describe (the simulator hands them over beside that tuple, so that level 1 reads no Python
    object per passenger): ids, origin and destination zone indices (into the city's zones),
    request times, and per passenger the zone index of the taxi the previous decision gave it
    and that taxi's id (-1: none; `PlanningState.previous_zones` / `previous_taxis`)."""

    requests: tuple[Request, ...]
    ids: np.ndarray
    origin: np.ndarray
    destination: np.ndarray
    time: np.ndarray
    previous_zone: np.ndarray
    previous_taxi: np.ndarray


class ArrayMapping(Mapping[int, int]):
    """A read-only mapping over two arrays of keys and values, made a dict only when read (the
    simulator's `previous_zones` / `previous_taxis`: most planners never read them)."""

    def __init__(self, keys: np.ndarray, values: np.ndarray) -> None:
        self._keys, self._values = keys, values
        self._dict: dict[int, int] | None = None

    def _made(self) -> dict[int, int]:
        if self._dict is None:
            self._dict = dict(zip(self._keys.tolist(), self._values.tolist(), strict=True))
        return self._dict

    def __getitem__(self, key: int) -> int:
        return self._made()[key]

    def __iter__(self) -> Iterator[int]:
        return iter(self._made())

    def __len__(self) -> int:
        return len(self._keys)


@dataclass(frozen=True, eq=False)
class PlanningState:
    """The state handed to a planner at decision step `step` (simulation time `time`).

    `requests` are the passengers to plan now: the new ones (`new_ids`) and the assigned ones whose
    pickup has not started (`replan_ids`), re-planned as in the authors' code. A request is
    visible once its time is below `time + lookahead` (paper: the decision interval; online: 1).
    The simulator's `vehicles` are a `Fleet` (arrays, views made on reading). `previous_zones`
    holds, for each replanned passenger, the zone id where the taxi the previous decision gave
    it stood then, and `previous_taxis` that taxi's id: the dispatcher's own last plan, which a
    planner may use as a warm start (level 1's zone flow does; no optimal value depends on it).
    `request_arrays` are the same requests as arrays (None: read `requests`), valid only for
    the very tuple they name (`RequestArrays.requests is requests`).
    """

    time: int
    step: int
    n_steps: int
    city: City
    vehicles: Sequence[VehicleView]
    requests: tuple[Request, ...]
    new_ids: frozenset[int]
    replan_ids: frozenset[int]
    semantics: Semantics
    horizon: int
    lookahead: int = 1
    previous_zones: Mapping[int, int] = field(default_factory=dict)
    previous_taxis: Mapping[int, int] = field(default_factory=dict)
    request_arrays: RequestArrays | None = None

    def arrays(self) -> RequestArrays | None:
        """`request_arrays` where they describe this state's `requests`, else None."""
        a = self.request_arrays
        return a if a is not None and a.requests is self.requests else None


@dataclass(frozen=True, eq=False)
class Plan:
    """A planner's answer: for each taxi id, the ordered passenger ids to append to its queue.

    `stats` carries timings and diagnostics (level-1/level-2 seconds, solver status, fallbacks,
    verdicts) that the simulator records per step. `moves` sends idle taxis empty to another
    zone: taxi id -> target zone id (a repositioning planner's; `docs/repositioning.md`).
    """

    routes: Mapping[int, tuple[int, ...]]
    stats: Mapping[str, Any] = field(default_factory=dict)
    moves: Mapping[int, int] = field(default_factory=dict)


@runtime_checkable
class Planner(Protocol):
    """Anything that turns a `PlanningState` into a `Plan` (dispatchers, baselines, LLM loops)."""

    name: str

    def plan(self, state: PlanningState) -> Plan: ...


def plans_every_step(planner: Planner) -> bool:
    """Whether the loop calls `planner` at steps with no passenger to plan too (a repositioning
    planner's `plans_every_step` is True: it may move idle taxis then); other planners are
    called only when there is a passenger to plan."""
    return bool(getattr(planner, "plans_every_step", False))
