"""Per-passenger records, the event log, and the run summary (the paper's fitness is the wait)."""

from __future__ import annotations

import csv
import json
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from modevolve.atomic import atomic_open, write_text_atomic
from modevolve.scenarios import Scenario
from modevolve.sim.records import RecordArrays
from modevolve.sim.state import Semantics

EVENT_ORDER = {"assigned": 0, "reached_pickup": 1, "picked_up": 2, "dropped_off": 3}
#: Metrics that measure the machine, not the run: wall-clock facts that never feed a result and
#: that a comparison of two runs' summaries (determinism, resumption) leaves out.
TIMING_KEYS = (
    "wall_s",
    "planner_s",
    "level1_s",
    "level2_s",
    "decision_p50_s",
    "decision_p99_s",
    "decision_max_s",
    "peak_rss_mb",
)


@dataclass(frozen=True, slots=True)
class Event:
    """One entry of the event log: `kind` is assigned, reached_pickup, picked_up or dropped_off."""

    time: int
    kind: str
    vehicle: int
    passenger: int
    zone: int

    def sort_key(self) -> tuple[int, int, int, int]:
        return (self.time, self.vehicle, EVENT_ORDER[self.kind], self.passenger)


@dataclass(frozen=True, slots=True)
class Move:
    """A repositioning move: `vehicle` drove empty from zone `origin` (departing at `depart`) to
    zone `destination` (arriving at `arrive` = depart + the travel time)."""

    vehicle: int
    origin: int
    destination: int
    depart: int
    arrive: int


@dataclass(frozen=True, slots=True)
class PassengerRecord:
    """A passenger's outcome; times in seconds; `wait` = max(pickup - request, 0)."""

    id: int
    origin: int
    destination: int
    request: int
    assigned: int
    vehicle: int
    pickup_arrival: int
    pickup: int
    dropoff: int
    wait: int
    served: bool


@dataclass(frozen=True, eq=False)
class SimResult:
    """Everything a run measured. `metrics` is the machine-readable summary (JSON); `moves` the
    repositioning moves in the order they were made."""

    scenario: Scenario
    records: tuple[PassengerRecord, ...]
    events: tuple[Event, ...]
    steps: tuple[dict[str, Any], ...]
    metrics: dict[str, Any]
    moves: tuple[Move, ...] = ()
    #: A compact run's records (`modevolve.sim.records`; `records` and `events` are then empty).
    arrays: RecordArrays | None = None

    @property
    def mean_wait_min(self) -> float:
        return float(self.metrics["mean_wait_min"])

    @property
    def total_wait_s(self) -> int:
        return int(self.metrics["total_wait_s"])

    def waits(self) -> np.ndarray:
        if self.arrays is not None:
            r = np.array([q.time for q in self.scenario.requests], dtype=np.int64)
            served: np.ndarray = self.arrays.waits(r)[self.arrays.served]
            return served
        return np.array([r.wait for r in self.records if r.served], dtype=np.int64)

    def write_json(self, path: str | Path) -> Path:
        path = Path(path)
        write_text_atomic(path, json.dumps(self.metrics, indent=2, default=_jsonable) + "\n")
        return path

    def write_records_csv(self, path: str | Path) -> Path:
        path = Path(path)
        if self.arrays is not None:
            return self.arrays.write_csv(self.scenario, path)
        fields = list(PassengerRecord.__dataclass_fields__)
        with atomic_open(path, newline="") as fh:
            w = csv.writer(fh)
            w.writerow(fields)
            for rec in self.records:
                w.writerow([getattr(rec, f) for f in fields])
        return path

    def write_events_csv(self, path: str | Path) -> Path:
        path = Path(path)
        with atomic_open(path, newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time", "kind", "vehicle", "passenger", "zone"])
            for e in self.events:
                w.writerow([e.time, e.kind, e.vehicle, e.passenger, e.zone])
        return path


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    if is_dataclass(x) and not isinstance(x, type):
        return asdict(x)
    return str(x)


def summarise(
    *,
    scenario: Scenario,
    planner_name: str,
    semantics: Semantics,
    interval: int,
    records: tuple[PassengerRecord, ...],
    events: tuple[Event, ...],
    steps: tuple[dict[str, Any], ...],
    driven_empty: dict[int, int],
    wall_s: float,
    planner_s: float,
    decision_s: tuple[float, ...] = (),
    moves: tuple[Move, ...] = (),
    arrays: RecordArrays | None = None,
) -> SimResult:
    """Compute the summary statistics of a run (waits, completion, vehicle time split, and the
    wall time of its decisions: `decision_s` holds each decision step's, planner included).

    `driven_empty` holds each taxi's empty driving, to pickups and on repositioning `moves`
    alike; the fleet's span for the idle time runs to the last drop-off or move arrival.
    A compact run gives `arrays` (and no `records`): the same values in the same order."""
    if arrays is None:
        served = [r for r in records if r.served]
        waits = np.array([r.wait for r in served], dtype=np.float64)
        n = len(records)
        n_served = len(served)
        completion = max((r.dropoff for r in served), default=0)
        occupied = sum(r.dropoff - r.pickup for r in served)
    else:
        times = np.array([q.time for q in scenario.requests], dtype=np.int64)
        mask = arrays.served
        waits = arrays.waits(times)[mask].astype(np.float64)
        n = len(scenario.requests)
        n_served = int(mask.sum())
        completion = int(arrays.dropoff[mask].max()) if n_served else 0
        occupied = int((arrays.dropoff[mask] - arrays.pickup[mask]).sum())
    empty = sum(driven_empty.values())
    span = max([completion, *(m.arrive for m in moves)])
    fleet_s = span * len(scenario.vehicles)

    def stat(f: Callable[[np.ndarray], Any]) -> float:
        return float(f(waits)) if len(waits) else 0.0

    metrics: dict[str, Any] = {
        "scenario": scenario.label,
        "city": scenario.city.name,
        "method": planner_name,
        "semantics": semantics,
        "interval_s": interval,
        "n_requests": n,
        "n_vehicles": len(scenario.vehicles),
        "horizon_s": scenario.horizon,
        "n_served": n_served,
        "total_wait_s": int(waits.sum()),
        "mean_wait_s": stat(np.mean),
        "mean_wait_min": stat(np.mean) / 60.0,
        "median_wait_s": stat(np.median),
        "p90_wait_s": stat(lambda w: np.percentile(w, 90)),
        "max_wait_s": stat(np.max),
        "zero_wait_share": float((waits == 0).mean()) if len(waits) else 0.0,
        "completion_time_s": int(completion),
        "vehicle_occupied_s": int(occupied),
        "vehicle_empty_s": int(empty),
        "vehicle_idle_s": int(fleet_s - occupied - empty),
        "empty_share": empty / (empty + occupied) if empty + occupied else 0.0,
        "empty_per_served_s": empty / n_served if n_served else 0.0,
        "reposition_moves": len(moves),
        "reposition_s": sum(m.arrive - m.depart for m in moves),
        "n_decisions": len(steps),
        "planner_s": planner_s,
        "wall_s": wall_s,
        **decision_percentiles(decision_s),
    }
    for key in ("level1_s", "level2_s", "fallbacks"):
        vals = [s[key] for s in steps if key in s]
        if vals:
            metrics[key] = sum(vals)
    if any("level1_route" in s for s in steps):
        metrics["level1_limited_steps"] = sum(int(s.get("level1_limited", 0)) for s in steps)
        routes = [s["level1_route"] for s in steps if s.get("level1_route")]
        metrics["level1_routes"] = {r: routes.count(r) for r in dict.fromkeys(routes)}
    return SimResult(scenario, records, events, steps, metrics, moves, arrays)


def decision_percentiles(decision_s: tuple[float, ...]) -> dict[str, float]:
    """p50, p99 and max of the decision wall times (0 for a run without decisions)."""
    d = np.array(decision_s, dtype=np.float64)
    if not len(d):
        return {"decision_p50_s": 0.0, "decision_p99_s": 0.0, "decision_max_s": 0.0}
    return {
        "decision_p50_s": float(np.percentile(d, 50)),
        "decision_p99_s": float(np.percentile(d, 99)),
        "decision_max_s": float(d.max()),
    }


def peak_rss_mb() -> float:
    """The peak resident memory of this process so far, in MB (`getrusage`; 0 where absent)."""
    try:
        import resource  # Unix only
    except ImportError:
        return 0.0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024  # bytes on macOS, else KiB
