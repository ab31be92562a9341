"""Scenarios: requests, vehicles and a horizon on a city; the paper's generator and suite S1..S9.

Generation follows the paper's appendix ("Dataset Description and Testing Scenario Generation"):
each request samples an OD pair from the city's OD frequency and a request time uniform in [0, T)
(whole seconds); each taxi starts at a uniformly random zone, available at time 0.
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modevolve.atomic import atomic_open, write_text_atomic
from modevolve.cities import City, load_city
from modevolve.cities.city import builtin_instance_dir
from modevolve.errors import DataError

DECISION_INTERVAL_S = 300

#: The paper's nine scenarios (Tables 1 and 2): name -> (P passengers, C taxis, T seconds).
SUITE: dict[str, tuple[int, int, int]] = {
    "S1": (35, 60, 600),
    "S2": (65, 80, 600),
    "S3": (100, 100, 600),
    "S4": (50, 60, 900),
    "S5": (100, 80, 900),
    "S6": (150, 100, 900),
    "S7": (70, 60, 1200),
    "S8": (130, 80, 1200),
    "S9": (200, 100, 1200),
}
#: Seed of each generated suite scenario: S{i} uses SUITE_SEED_BASE + i (S2 is the released one).
SUITE_SEED_BASE = 2025
_NAME = re.compile(r"^P(\d+)_C(\d+)_T(\d+)$")


@dataclass(frozen=True, slots=True)
class Request:
    """A passenger request: zone ids of origin and destination, request time in seconds."""

    id: int
    origin: int
    destination: int
    time: int


@dataclass(frozen=True, slots=True)
class Vehicle:
    """A taxi: start zone id and the time it becomes available."""

    id: int
    start: int
    available: int = 0


@dataclass(frozen=True, eq=False)
class Scenario:
    """A city, its requests and vehicles, and the horizon T within which requests occur."""

    city: City
    requests: tuple[Request, ...]
    vehicles: tuple[Vehicle, ...]
    horizon: int
    name: str = ""
    seed: int | None = None
    source: str = ""

    def __post_init__(self) -> None:
        validate_scenario(self)

    @property
    def label(self) -> str:
        return self.name or f"P{len(self.requests)}_C{len(self.vehicles)}_T{self.horizon}"

    def summary(self) -> dict[str, object]:
        times = [r.time for r in self.requests]
        return {
            "name": self.label,
            "city": self.city.name,
            "passengers": len(self.requests),
            "taxis": len(self.vehicles),
            "horizon_s": self.horizon,
            "seed": self.seed,
            "source": self.source,
            "first_request_s": min(times) if times else None,
            "last_request_s": max(times) if times else None,
        }


def validate_scenario(s: Scenario) -> None:
    """Raise `DataError` for unknown zones, negative or out-of-horizon times, duplicate ids."""
    if s.horizon <= 0:
        raise DataError(f"scenario {s.label}: horizon must be positive, got {s.horizon}")
    if not s.vehicles:
        raise DataError(f"scenario {s.label}: at least one taxi is needed")
    for kind, items in (("passenger", s.requests), ("taxi", s.vehicles)):
        ids = [x.id for x in items]
        if len(set(ids)) != len(ids):
            dup = next(i for i in ids if ids.count(i) > 1)
            raise DataError(f"scenario {s.label}: duplicate {kind} id {dup}")
    for r in s.requests:
        where = f"passenger {r.id}"
        s.city.zone_index(r.origin, where)
        s.city.zone_index(r.destination, where)
        if r.time < 0:
            raise DataError(f"{where}: negative request time {r.time}")
        if r.time >= s.horizon:
            raise DataError(
                f"{where}: request time {r.time} is not inside the horizon [0, {s.horizon})"
            )
    for v in s.vehicles:
        s.city.zone_index(v.start, f"taxi {v.id}")
        if v.available < 0:
            raise DataError(f"taxi {v.id}: negative available time {v.available}")


def make_scenario(
    city: City | str, passengers: int, taxis: int, horizon: int, seed: int = 0, name: str = ""
) -> Scenario:
    """Generate a scenario as in the paper, fully determined by `seed`."""
    if isinstance(city, str):
        city = load_city(city)
    if passengers < 0 or taxis <= 0 or horizon <= 0:
        raise DataError(
            f"need passengers >= 0, taxis > 0, horizon > 0; got {passengers}, {taxis}, {horizon}"
        )
    rng = np.random.default_rng(seed)
    n = city.n_zones
    probs = city.od_frequency.ravel()
    pairs = rng.choice(n * n, size=passengers, p=probs / probs.sum())
    times = rng.integers(0, horizon, size=passengers)
    starts = rng.integers(0, n, size=taxis)
    z = city.zone_ids
    requests = tuple(
        Request(i, z[int(k) // n], z[int(k) % n], int(t))
        for i, (k, t) in enumerate(zip(pairs, times, strict=True))
    )
    vehicles = tuple(Vehicle(i, z[int(s)], 0) for i, s in enumerate(starts))
    label = name or f"P{passengers}_C{taxis}_T{horizon}"
    return Scenario(
        city, requests, vehicles, horizon, label, seed, source=f"generated(seed={seed})"
    )


def suite_scenario(city: City | str, key: str) -> Scenario:
    """The paper's scenario S1..S9 of a city: S2 is the released instance, others generated."""
    key = key.upper()
    if key not in SUITE:
        raise DataError(f"unknown suite scenario {key!r}; choose one of {', '.join(SUITE)}")
    if isinstance(city, str):
        city = load_city(city)
    p, c, t = SUITE[key]
    if key == "S2" and city.source.startswith("builtin:"):
        s = load_instance(builtin_instance_dir(city.name), city, horizon=t)
        return Scenario(s.city, s.requests, s.vehicles, t, f"S2 P{p}_C{c}_T{t}", None, s.source)
    seed = SUITE_SEED_BASE + int(key[1:])
    return make_scenario(city, p, c, t, seed=seed, name=f"{key} P{p}_C{c}_T{t}")


def resolve_scenario(
    city: City | str, spec: str, seed: int = 0, horizon: int | None = None
) -> Scenario:
    """Turn a CLI `--scenario` value into a Scenario: S1..S9, `P65_C80_T600`, or a directory."""
    if isinstance(city, str):
        city = load_city(city)
    if spec.upper() in SUITE:
        return suite_scenario(city, spec)
    m = _NAME.match(spec)
    if m:
        p, c, t = (int(x) for x in m.groups())
        return make_scenario(city, p, c, horizon or t, seed=seed)
    path = Path(spec)
    if path.is_dir():
        return load_instance(path, city, horizon=horizon)
    raise DataError(
        f"--scenario {spec!r} is neither S1..S9, a name like P65_C80_T600, nor an instance folder"
    )


def default_horizon(last_request_time: int, interval: int = DECISION_INTERVAL_S) -> int:
    """The smallest multiple of the decision interval strictly above the last request time."""
    return (last_request_time // interval + 1) * interval


def _read_csv(file: Path, required: list[str]) -> list[tuple[int, dict[str, str]]]:
    if not file.is_file():
        raise DataError(f"{file}: file not found")
    with file.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        missing = [c for c in required if c not in header]
        if missing:
            raise DataError(f"{file}, row 1: missing column(s) {', '.join(missing)}; got {header}")
        reader.fieldnames = header
        rows = []
        for r, row in enumerate(reader, start=2):
            if None in row or any(row.get(c) is None for c in required):
                raise DataError(f"{file}, row {r}: expected {len(header)} fields")
            rows.append((r, {k: (v or "").strip() for k, v in row.items()}))
    return rows


def _cell_int(file: Path, r: int, row: dict[str, str], col: str) -> int:
    text = row[col]
    try:
        value = float(text)
    except ValueError:
        raise DataError(f"{file}, row {r}, column {col}: {text!r} is not a number") from None
    if not math.isfinite(value) or not value.is_integer():
        raise DataError(f"{file}, row {r}, column {col}: {text!r} is not a whole number")
    return int(value)


def load_instance(path: str | Path, city: City | str | None = None, horizon: int | None = None):
    """Read an instance directory (`passengers.csv`, `taxis.csv`, optional `scenario.json`)."""
    path = Path(path)
    meta: dict[str, object] = {}
    meta_file = path / "scenario.json"
    if meta_file.is_file():
        try:
            meta = json.loads(meta_file.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise DataError(f"{meta_file}: invalid JSON ({e})") from None
    if city is None:
        city = str(meta.get("city", "")) or None
        if city is None:
            raise DataError(f"{path}: no city given and no 'city' in scenario.json")
    if isinstance(city, str):
        city = load_city(city)
    pfile, tfile = path / "passengers.csv", path / "taxis.csv"
    requests = []
    for r, row in _read_csv(pfile, ["passenger_id", "origin", "destination", "arrival_time"]):
        req = Request(
            _cell_int(pfile, r, row, "passenger_id"),
            _cell_int(pfile, r, row, "origin"),
            _cell_int(pfile, r, row, "destination"),
            _cell_int(pfile, r, row, "arrival_time"),
        )
        for col, z in (("origin", req.origin), ("destination", req.destination)):
            city.zone_index(z, f"{pfile}, row {r}, column {col}")
        if req.time < 0:
            raise DataError(f"{pfile}, row {r}, column arrival_time: negative time {req.time}")
        if row.get("time_slot"):
            slot = _cell_int(pfile, r, row, "time_slot")
            if slot != req.time // DECISION_INTERVAL_S:
                raise DataError(
                    f"{pfile}, row {r}, column time_slot: {slot} != arrival_time // 300 "
                    f"= {req.time // DECISION_INTERVAL_S}"
                )
        requests.append(req)
    vehicles = []
    for r, row in _read_csv(tfile, ["taxi_id", "start_pos", "arrival_time"]):
        v = Vehicle(
            _cell_int(tfile, r, row, "taxi_id"),
            _cell_int(tfile, r, row, "start_pos"),
            _cell_int(tfile, r, row, "arrival_time"),
        )
        city.zone_index(v.start, f"{tfile}, row {r}, column start_pos")
        if v.available < 0:
            raise DataError(f"{tfile}, row {r}, column arrival_time: negative time {v.available}")
        vehicles.append(v)
    if horizon is None:
        if "horizon" in meta:
            horizon = int(meta["horizon"])  # type: ignore[call-overload]
        else:
            horizon = default_horizon(max((q.time for q in requests), default=0))
    requests.sort(key=lambda q: (q.time, q.id))
    return Scenario(
        city,
        tuple(requests),
        tuple(vehicles),
        horizon,
        str(meta.get("name", path.name)),
        None,
        str(path),
    )


def save_instance(scenario: Scenario, path: str | Path) -> Path:
    """Write a scenario as an instance directory that `load_instance` reads back identically."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    with atomic_open(path / "passengers.csv", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["passenger_id", "origin", "destination", "arrival_time", "time_slot"])
        for r in scenario.requests:
            w.writerow([r.id, r.origin, r.destination, r.time, r.time // DECISION_INTERVAL_S])
    with atomic_open(path / "taxis.csv", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["taxi_id", "start_pos", "arrival_time"])
        for v in scenario.vehicles:
            w.writerow([v.id, v.start, v.available])
    meta = {
        "city": scenario.city.source.removeprefix("builtin:"),
        "horizon": scenario.horizon,
        "name": scenario.label,
        "seed": scenario.seed,
    }
    write_text_atomic(path / "scenario.json", json.dumps(meta, indent=2) + "\n")
    return path
