"""Statistics and derived series of bench results: means, paired differences with confidence
intervals, wait heat maps (zone x pickup-time slot), fleet state over time."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

#: Pickup-time slot of the heat maps (the paper's Figures: 600 s New York, 800 s Chicago).
HEATMAP_SLOT_S = {"nyc": 600, "chicago": 800}
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


@dataclass(frozen=True, slots=True)
class Interval:
    """An estimate with a two-sided confidence interval; `method` is ``t`` or ``bootstrap``."""

    mean: float
    low: float
    high: float
    n: int
    method: str

    def text(self, digits: int = 2) -> str:
        if math.isnan(self.low):
            return f"{self.mean:+.{digits}f}"
        return f"{self.mean:+.{digits}f} [{self.low:+.{digits}f}, {self.high:+.{digits}f}]"

    @property
    def significant(self) -> bool:
        return not math.isnan(self.low) and (self.low > 0 or self.high < 0)


def mean_std(values: Sequence[float]) -> tuple[float, float, int]:
    """Mean, sample standard deviation (0 for a single value) and count."""
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return math.nan, math.nan, 0
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0, int(a.size)


def _too_few(a: np.ndarray, method: str) -> Interval | None:
    """The interval of fewer than two differences (NaN bounds), else None."""
    if a.size >= 2:
        return None
    return Interval(float(a.mean()) if a.size else math.nan, math.nan, math.nan, a.size, method)


def t_interval(diffs: Sequence[float], level: float = 0.95) -> Interval:
    """Mean of paired differences with a Student-t interval (NaN bounds for fewer than 2)."""
    a = np.asarray(diffs, dtype=float)
    if (few := _too_few(a, "t")) is not None:
        return few
    m, n = float(a.mean()), int(a.size)
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * float(a.std(ddof=1)) / math.sqrt(n)
    return Interval(m, m - half, m + half, n, "t")


def bootstrap_interval(
    diffs: Sequence[float] | np.ndarray,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Interval:
    """Mean of paired differences with a percentile bootstrap interval (seeded: reproducible)."""
    a = np.asarray(diffs, dtype=float)
    if (few := _too_few(a, "bootstrap")) is not None:
        return few
    m, n = float(a.mean()), int(a.size)
    rng = np.random.default_rng(seed)
    means = a[rng.integers(0, n, size=(resamples, n))].mean(axis=1)
    lo, hi = np.percentile(means, [50 * (1 - level), 50 * (1 + level)])
    return Interval(m, float(lo), float(hi), n, "bootstrap")


Records = dict[str, np.ndarray]
#: An event of a run's log: (time, kind, vehicle, passenger, zone).
Event = tuple[int, str, int, int, int]


def read_records(path: str | Path) -> Records:
    """A run's per-passenger records CSV as integer columns (``served`` as 0/1)."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return {}
    out: Records = {}
    for key in rows[0]:
        if key == "served":
            out[key] = np.array([r[key] in ("True", "1", "true") for r in rows], dtype=bool)
        else:
            out[key] = np.array([int(r[key]) for r in rows], dtype=np.int64)
    return out


def read_events(path: str | Path) -> list[Event]:
    with Path(path).open(newline="", encoding="utf-8") as fh:
        return [
            (int(r["time"]), r["kind"], int(r["vehicle"]), int(r["passenger"]), int(r["zone"]))
            for r in csv.DictReader(fh)
        ]


def served_waits_min(rec: Records) -> np.ndarray:
    if not rec:
        return np.zeros(0)
    return rec["wait"][rec["served"]] / 60.0


def paired_wait_diffs(method: Records, reference: Records) -> np.ndarray:
    """Per-passenger wait difference (min), method minus reference, over passengers served in
    both runs (same scenario, so the same passenger ids)."""
    if not method or not reference:
        return np.zeros(0)
    ref = {
        int(i): int(w)
        for i, w, s in zip(reference["id"], reference["wait"], reference["served"], strict=True)
        if s
    }
    return np.array(
        [
            (int(w) - ref[int(i)]) / 60.0
            for i, w, s in zip(method["id"], method["wait"], method["served"], strict=True)
            if s and int(i) in ref
        ]
    )


def wait_heatmap(
    rec: Records, zone_ids: Sequence[int], slot_s: int, max_slots: int | None = None
) -> np.ndarray:
    """Mean wait (min) of the passengers picked up in each (origin zone, pickup-time slot);
    slot k holds pickups in [k * slot_s, (k + 1) * slot_s). NaN where nobody was picked up.
    With `max_slots`, the last column gathers every later slot too."""
    if not rec or not rec["served"].any():
        return np.full((len(zone_ids), 1), np.nan)
    s = rec["served"]
    slots = rec["pickup"][s] // slot_s
    if max_slots is not None:
        slots = np.minimum(slots, max_slots - 1)
    n_slots = int(slots.max()) + 1
    index = {int(z): k for k, z in enumerate(zone_ids)}
    total = np.zeros((len(zone_ids), n_slots))
    count = np.zeros((len(zone_ids), n_slots))
    for z, k, w in zip(rec["origin"][s], slots, rec["wait"][s], strict=True):
        total[index[int(z)], int(k)] += w / 60.0
        count[index[int(z)], int(k)] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def slots_to_finish(rec: Records, slot_s: int) -> int:
    """How many pickup-time slots it takes to pick up every served passenger."""
    if not rec or not rec["served"].any():
        return 0
    return int(rec["pickup"][rec["served"]].max()) // slot_s + 1


def task_intervals(rec: Records, events: Sequence[Event]) -> list[tuple[int, int, int, int, int]]:
    """(vehicle, departure, pickup arrival, pickup, drop-off) of every served task.

    A task departs when it becomes its taxi's head: at its final assignment or at the previous
    task's drop-off, whichever is later (the simulator's rule; taxis available at time 0)."""
    last_assigned: dict[int, int] = {}
    for t, kind, _v, p, _z in events:
        if kind == "assigned":
            last_assigned[p] = t
    by_vehicle: dict[int, list[tuple[int, int, int, int]]] = {}
    for i, v, arr, pick, drop, s in zip(
        rec["id"],
        rec["vehicle"],
        rec["pickup_arrival"],
        rec["pickup"],
        rec["dropoff"],
        rec["served"],
        strict=True,
    ):
        if s:
            by_vehicle.setdefault(int(v), []).append((int(arr), int(pick), int(drop), int(i)))
    out = []
    for v, tasks in sorted(by_vehicle.items()):
        free = 0
        for arr, pick, drop, pid in sorted(tasks, key=lambda x: x[2]):
            dep = max(last_assigned.get(pid, 0), free)
            out.append((v, dep, arr, pick, drop))
            free = drop
    return out


def fleet_state(
    rec: Records,
    events: Sequence[Event],
    n_vehicles: int,
    step_s: int = 30,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Taxis occupied (passenger on board), empty (driving to a pickup) and idle (the rest:
    parked, or waiting at a pickup for the request time) at times 0, step_s, ... until the last
    drop-off. The same split as the run's vehicle_occupied_s / vehicle_empty_s / vehicle_idle_s."""
    tasks = task_intervals(rec, events)
    end = max((t[4] for t in tasks), default=0)
    times = np.arange(0, end + step_s, step_s)
    occupied = np.zeros(times.size, dtype=np.int64)
    empty = np.zeros(times.size, dtype=np.int64)
    for _v, dep, arr, pick, drop in tasks:
        occupied += (times >= pick) & (times < drop)
        empty += (times >= dep) & (times < arr)
    return times, occupied, empty, n_vehicles - occupied - empty


def fleet_seconds(rec: Records, events: Sequence[Event]) -> tuple[int, int]:
    """Total occupied and empty-driving seconds of the fleet (equal to the run's metrics)."""
    tasks = task_intervals(rec, events)
    return sum(d - p for _, _, _, p, d in tasks), sum(a - dep for _, dep, a, _, _ in tasks)
