"""Compact per-passenger records for long runs (issue 23, bounded memory; docs/city-day.md).

A run in compact mode (`compact_records`) keeps each passenger's outcome in a few int64 arrays
by request index, about 64 bytes a passenger, instead of a `PassengerRecord` and four or more
`Event` objects (over 1 KB): the event log is not kept. The records CSV is written from the
arrays in chunks, byte for byte what `SimResult.write_records_csv` writes from the records, and
the summary is computed from the same values in the same order (bit-identical).

Why arrays and not rows streamed to the file as passengers finish: the CSV is in request order
and a day's passengers finish in another (a day's ids are its draw order, not its time order),
so a streamed file would have to be read back whole and sorted; the arrays are that index.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from modevolve.atomic import atomic_open
from modevolve.scenarios import Scenario

#: From this many requests on `modevolve simulate` runs compact (also with `--records`).
COMPACT_MIN_REQUESTS = 10_000
#: Rows formatted and written at a time.
CSV_CHUNK = 8192
#: The CSV's columns, `PassengerRecord`'s fields in order.
RECORD_FIELDS = (
    "id",
    "origin",
    "destination",
    "request",
    "assigned",
    "vehicle",
    "pickup_arrival",
    "pickup",
    "dropoff",
    "wait",
    "served",
)

_compact: ContextVar[bool] = ContextVar("modevolve_sim_compact", default=False)


@contextmanager
def compact_records(on: bool = True) -> Iterator[None]:
    """Run every `simulate` in the block in compact mode (`on`), or as usual."""
    token = _compact.set(on)
    try:
        yield
    finally:
        _compact.reset(token)


def compact_mode() -> bool:
    """Whether `simulate` runs in compact mode here (`compact_records`)."""
    return _compact.get()


class RecordBook:
    """What the engine records of each passenger during a compact run, by request index."""

    __slots__ = ("arrays",)

    def __init__(self, n: int) -> None:
        def full(fill: int) -> np.ndarray:
            return np.full(n, fill, dtype=np.int64)

        self.arrays = RecordArrays(
            assigned=full(-1),
            n_assigned=full(0),
            last_assigned=full(-1),
            n_finished=full(0),
            vehicle=full(-1),
            pickup_arrival=full(-1),
            pickup=full(-1),
            dropoff=full(-1),
        )

    def assigned_many(self, ks: np.ndarray, vehicles: np.ndarray, t: int) -> None:
        """The distinct passengers `ks` were assigned to `vehicles` (one each) at decision time t
        (the first time is kept)."""
        a = self.arrays
        a.assigned[ks[a.n_assigned[ks] == 0]] = t
        a.n_assigned[ks] += 1
        a.last_assigned[ks] = vehicles

    def finished(self, k: int, vehicle: int, arrive: int, pick: int, drop: int) -> None:
        """Passenger k was reached, picked up and dropped off by `vehicle` (its whole ride)."""
        a = self.arrays
        a.n_finished[k] += 1
        a.vehicle[k], a.pickup_arrival[k], a.pickup[k], a.dropoff[k] = vehicle, arrive, pick, drop


@dataclass(frozen=True, eq=False)
class RecordArrays:
    """Every passenger's outcome by request index: first assignment time (-1: never),
    assignments made, the vehicle of the last one, rides recorded (1 when served), and the
    serving vehicle, pickup arrival, pickup and drop-off (-1 when unserved)."""

    assigned: np.ndarray
    n_assigned: np.ndarray
    last_assigned: np.ndarray
    n_finished: np.ndarray
    vehicle: np.ndarray
    pickup_arrival: np.ndarray
    pickup: np.ndarray
    dropoff: np.ndarray

    @property
    def served(self) -> np.ndarray:
        return self.n_finished > 0

    def waits(self, request_times: np.ndarray) -> np.ndarray:
        """max(pickup - request, 0) for a served passenger, -1 for another."""
        return np.where(self.served, np.maximum(self.pickup - request_times, 0), -1)

    def write_csv(self, scenario: Scenario, path: str | Path) -> Path:
        """The records CSV (atomically; `PassengerRecord`'s columns, in request order)."""
        path = Path(path)
        with atomic_open(path, newline="") as fh:
            self._write(scenario, fh)
        return path

    def _write(self, scenario: Scenario, fh: IO[Any]) -> None:
        reqs = scenario.requests
        r = np.array([q.time for q in reqs], dtype=np.int64)
        waits = self.waits(r)
        served = self.served
        w = csv.writer(fh)
        w.writerow(RECORD_FIELDS)
        for lo in range(0, len(reqs), CSV_CHUNK):
            hi = min(lo + CSV_CHUNK, len(reqs))
            cols = [
                self.assigned[lo:hi].tolist(),
                self.vehicle[lo:hi].tolist(),
                self.pickup_arrival[lo:hi].tolist(),
                self.pickup[lo:hi].tolist(),
                self.dropoff[lo:hi].tolist(),
                waits[lo:hi].tolist(),
                served[lo:hi].tolist(),
            ]
            w.writerows(
                [q.id, q.origin, q.destination, q.time, *row]
                for q, row in zip(reqs[lo:hi], zip(*cols, strict=True), strict=True)
            )


__all__ = [
    "COMPACT_MIN_REQUESTS",
    "CSV_CHUNK",
    "RECORD_FIELDS",
    "RecordArrays",
    "RecordBook",
    "compact_mode",
    "compact_records",
]
