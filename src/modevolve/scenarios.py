"""Scenarios: requests, vehicles and a horizon on a city; the paper's generator and suite S1..S9.

Generation follows the paper's appendix ("Dataset Description and Testing Scenario Generation"):
each request samples an OD pair from the city's OD frequency and a request time uniform in [0, T)
(whole seconds); each taxi starts at a uniformly random zone, available at time 0.

A day (`DAY_P200000_C4000`, not in the paper): the same OD draw, over T = 86400 s, with each
request's hour drawn by the city's time-of-day profile (`modevolve.cities.profile`) and its
second uniform within that hour; `--horizon H` keeps the window [0, H) of that same day.
`DAY_P200000_C4000_H07-08` is that day's hours [7, 8) alone, its times shifted to start at 0.
A trailing `_S` (`DAY_P200000_C4000_S`) starts the taxis spread by the demand of the first
simulated hour instead of uniformly (`TAXI_STARTS`; docs/city-day.md).
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from modevolve.atomic import atomic_open, write_text_atomic
from modevolve.cities import City, load_city
from modevolve.cities.city import MAX_ID, builtin_instance_dir
from modevolve.cities.profile import demand_profile
from modevolve.errors import DataError
from modevolve.userfiles import read_csv, read_json, validation_message, whole_number

DECISION_INTERVAL_S = 300

#: Limits of a scenario (README "Limits"), checked before anything is allocated: generous for
#: real use (a city's day is about 400,000 requests and 20,000 taxis).
MAX_PASSENGERS = 500_000
MAX_TAXIS = 50_000
#: The longest horizon (and so the latest request time + 1): one week, in seconds.
MAX_HORIZON_S = 7 * 24 * 3600
#: Seeds are whole numbers in [0, MAX_SEED].
MAX_SEED = 2**32 - 1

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
#: A day scenario's name: `DAY_P<requests>_C<taxis>`, optionally `_H<a>-<b>`: the window of
#: hours [a, b) of that day (groups 3 and 4; `day_window` reads them), then optionally `_S`:
#: taxis spread by demand (group 5; `day_taxi_start` reads it).
DAY_NAME = re.compile(r"^DAY_P(\d+)_C(\d+)(?:_H(\d{1,2})-(\d{1,2}))?(_S)?$")
#: Where a day's taxis start: `uniform` (a uniformly random zone each, the paper's generator) or
#: `demand` (a zone drawn by the origin shares of the first simulated hour's expected requests).
TAXI_STARTS = ("uniform", "demand")
DAY_S = 24 * 3600
HOUR_S = 3600


def day_window(label: str) -> tuple[int, int] | None:
    """The hours [a, b) of a day-window name (`DAY_P.._C.._H07-08` -> (7, 8)); None for any
    other name. A window outside 0 <= a < b <= 24 is a one-line `DataError`."""
    m = DAY_NAME.match(label)
    if m is None or m.group(3) is None:
        return None
    a, b = int(m.group(3)), int(m.group(4))
    if not 0 <= a < b <= 24:
        raise DataError(
            f"--scenario {label!r}: the window _H<a>-<b> needs hours 0 <= a < b <= 24, like _H07-08"
        )
    return a, b


def day_taxi_start(label: str) -> str:
    """`demand` for a day name ending in `_S` (`DAY_P.._C.._S`), else `uniform`."""
    m = DAY_NAME.match(label)
    return "demand" if m is not None and m.group(5) else "uniform"


def origin_shares(city: City) -> tuple[float, ...]:
    """Each zone's share of the requests' origins (by zone index): the OD frequency's row sums,
    normalised (uniform when it is all zero). The share of every hour of a day alike, as a day
    draws OD pairs independently of their hours; the repositioning forecast reads it too."""
    rows = city.od_frequency.sum(axis=1)
    total = float(rows.sum())
    n = city.n_zones
    return tuple(float(x) / total for x in rows) if total > 0 else (1.0 / n,) * n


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
    if not 0 < s.horizon <= MAX_HORIZON_S:
        raise DataError(
            f"scenario {s.label}: the horizon must be 1 to {MAX_HORIZON_S} s (one week), "
            f"got {s.horizon}"
        )
    if not s.vehicles:
        raise DataError(f"scenario {s.label}: at least one taxi is needed")
    check_sizes(len(s.requests), len(s.vehicles), s.horizon, s.label, min_passengers=0)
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
        if not 0 <= v.available <= MAX_HORIZON_S:
            raise DataError(
                f"taxi {v.id}: available time {v.available} is not in [0, {MAX_HORIZON_S}]"
            )


def check_sizes(
    passengers: int, taxis: int, horizon: int, what: str = "scenario", min_passengers: int = 1
) -> None:
    """Refuse sizes outside the documented limits (before anything is allocated for them)."""
    for noun, n, low, high in (
        ("passengers", passengers, min_passengers, MAX_PASSENGERS),
        ("taxis", taxis, 1, MAX_TAXIS),
        ("horizon (s)", horizon, 1, MAX_HORIZON_S),
    ):
        if not low <= n <= high:
            raise DataError(f"{what}: {noun} must be {low} to {high:,}, got {n:,}")


def check_seed(seed: int, what: str = "seed") -> int:
    """`seed` if it is a whole number in [0, MAX_SEED]; a `DataError` otherwise."""
    if (
        isinstance(seed, bool)
        or not isinstance(seed, int | np.integer)
        or not 0 <= seed <= MAX_SEED
    ):
        raise DataError(f"{what} must be a whole number in [0, {MAX_SEED}], got {seed}")
    return int(seed)


def make_scenario(
    city: City | str, passengers: int, taxis: int, horizon: int, seed: int = 0, name: str = ""
) -> Scenario:
    """Generate a scenario as in the paper, fully determined by `seed`."""
    if isinstance(city, str):
        city = load_city(city)
    label = name or f"P{passengers}_C{taxis}_T{horizon}"
    check_sizes(passengers, taxis, horizon, label)
    rng = np.random.default_rng(check_seed(seed))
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
    return Scenario(
        city, requests, vehicles, horizon, label, seed, source=f"generated(seed={seed})"
    )


def make_day_scenario(
    city: City | str,
    passengers: int,
    taxis: int,
    seed: int = 0,
    name: str = "",
    horizon: int | None = None,
    window: tuple[int, int] | None = None,
    taxi_start: str = "uniform",
) -> Scenario:
    """A generated day, fully determined by `seed`: OD pairs as `make_scenario` draws them, each
    request's hour by the city's demand profile, then its second uniform within the hour.
    `window` (a, b) keeps the requests of hours [a, b) of that same day with their times shifted
    by -a h, and the same taxis (start zones as the day draws them, available at the window's
    start); `horizon` (at most the day's, or the window's length) keeps its first seconds.
    `taxi_start` `demand` draws each taxi's zone by `origin_shares` (the expected origins of the
    first simulated hour) instead of uniformly, as the same fourth draw of the generator."""
    if isinstance(city, str):
        city = load_city(city)
    if taxi_start not in TAXI_STARTS:
        raise DataError(f"taxi start must be {' or '.join(TAXI_STARTS)}, got {taxi_start!r}")
    start, length = (window[0] * HOUR_S, (window[1] - window[0]) * HOUR_S) if window else (0, DAY_S)
    label = name or f"DAY_P{passengers}_C{taxis}" + (
        f"_H{window[0]:02d}-{window[1]:02d}" if window else ""
    ) + ("_S" if taxi_start == "demand" else "")
    check_sizes(passengers, taxis, DAY_S, label)
    horizon = length if horizon is None else horizon
    if not 0 < horizon <= length:
        raise DataError(f"{label}: a window of the day is 1 to {length} s, got {horizon}")
    shares = np.array(demand_profile(city))
    rng = np.random.default_rng(check_seed(seed))
    n = city.n_zones
    probs = city.od_frequency.ravel()
    pairs = rng.choice(n * n, size=passengers, p=probs / probs.sum())
    hours = rng.choice(len(shares), size=passengers, p=shares / shares.sum())
    times = hours * 3600 + rng.integers(0, 3600, size=passengers)
    if taxi_start == "demand":
        share = np.array(origin_shares(city))
        starts = rng.choice(n, size=taxis, p=share / share.sum())
    else:
        starts = rng.integers(0, n, size=taxis)
    z = city.zone_ids
    requests = tuple(
        Request(i, z[int(k) // n], z[int(k) % n], int(t) - start)
        for i, (k, t) in enumerate(zip(pairs, times, strict=True))
        if start <= t < start + horizon
    )
    vehicles = tuple(Vehicle(i, z[int(s)], 0) for i, s in enumerate(starts))
    return Scenario(
        city, requests, vehicles, horizon, label, seed, source=f"generated-day(seed={seed})"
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
    """Turn a CLI `--scenario` value into a Scenario: S1..S9, `P65_C80_T600`, a day
    `DAY_P200000_C4000`, or a directory."""
    if horizon is not None and not 0 < horizon <= MAX_HORIZON_S:
        raise DataError(f"--horizon must be 1 to {MAX_HORIZON_S} s (one week), got {horizon}")
    if isinstance(city, str):
        city = load_city(city)
    if spec.upper() in SUITE:
        return suite_scenario(city, spec)
    m = _NAME.match(spec)
    if m:
        p, c, t = (int(x) for x in m.groups())
        return make_scenario(city, p, c, horizon or t, seed=seed)
    day = DAY_NAME.match(spec)
    if day:
        window = day_window(spec)
        length = (window[1] - window[0]) * HOUR_S if window else DAY_S
        if horizon is not None and horizon > length:
            raise DataError(
                f"--horizon {horizon}: {spec} lasts {length} s (a smaller --horizon keeps its "
                "first seconds)"
            )
        p, c = int(day.group(1)), int(day.group(2))
        return make_day_scenario(
            city,
            p,
            c,
            seed=seed,
            horizon=horizon or length,
            window=window,
            taxi_start=day_taxi_start(spec),
        )
    path = Path(spec)
    if path.is_dir():
        return load_instance(path, city, horizon=horizon)
    if spec.upper().startswith("DAY"):
        raise DataError(
            f"--scenario {spec!r}: a day is named DAY_P<requests>_C<taxis>, like DAY_P200000_C4000 "
            "(a window of its hours: DAY_P200000_C4000_H07-08; taxis spread by demand: _S)"
        )
    raise DataError(
        f"--scenario {spec!r} is neither S1..S9, a name like P65_C80_T600 or DAY_P200000_C4000, "
        "nor an instance folder"
    )


def default_horizon(last_request_time: int, interval: int = DECISION_INTERVAL_S) -> int:
    """The smallest multiple of the decision interval strictly above the last request time."""
    return (last_request_time // interval + 1) * interval


class ScenarioMeta(BaseModel):
    """`scenario.json` of an instance folder (other keys are ignored)."""

    model_config = ConfigDict(frozen=True, extra="ignore", strict=True)

    city: str | None = None
    horizon: int | None = Field(default=None, ge=1, le=MAX_HORIZON_S)
    name: str | None = None
    seed: int | None = Field(default=None, ge=0, le=MAX_SEED)


def read_scenario_meta(folder: str | Path) -> ScenarioMeta:
    """An instance folder's `scenario.json` (empty when absent); a `DataError` when broken."""
    file = Path(folder) / "scenario.json"
    if not file.is_file():
        return ScenarioMeta()
    try:
        return ScenarioMeta.model_validate(read_json(file))
    except ValidationError as e:
        raise DataError(validation_message(e, ScenarioMeta, f"{file}:")) from None


def _read_csv(file: Path, required: list[str]) -> list[tuple[int, dict[str, str]]]:
    rows = [
        (r, row) for r, row in enumerate(read_csv(file), start=1) if any(c.strip() for c in row)
    ]
    if not rows:
        raise DataError(f"{file}: the file is empty (expected a header: {', '.join(required)})")
    header = [h.strip() for h in rows[0][1]]
    missing = [c for c in required if c not in header]
    if missing:
        raise DataError(f"{file}, row 1: missing column(s) {', '.join(missing)}; got {header}")
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:  # which of the two would be read is a guess: the user must say
        raise DataError(f"{file}, row 1: column(s) {', '.join(twice)} given more than once")
    out = []
    for r, row in rows[1:]:
        if len(row) != len(header):
            raise DataError(f"{file}, row {r}: expected {len(header)} fields, got {len(row)}")
        out.append((r, {k: v.strip() for k, v in zip(header, row, strict=True)}))
    return out


#: The range of each whole-number column of an instance's CSV files.
_COLUMN_RANGES = {
    "passenger_id": (0, MAX_ID),
    "taxi_id": (0, MAX_ID),
    "origin": (0, MAX_ID),
    "destination": (0, MAX_ID),
    "start_pos": (0, MAX_ID),
    "time_slot": (0, MAX_HORIZON_S // DECISION_INTERVAL_S),
}


_ZONE_COLUMNS = ("origin", "destination", "start_pos")


def _cell_int(file: Path, r: int, row: dict[str, str], col: str, high: int | None = None) -> int:
    low, top = _COLUMN_RANGES.get(col, (0, MAX_HORIZON_S))
    noun = "time" if col.endswith("time") else "zone" if col in _ZONE_COLUMNS else "id"
    where = f"{file}, row {r}, column {col}"
    return whole_number(row[col], where, low, top if high is None else high, noun)


def load_instance(
    path: str | Path, city: City | str | None = None, horizon: int | None = None
) -> Scenario:
    """Read an instance directory (`passengers.csv`, `taxis.csv`, optional `scenario.json`)."""
    path = Path(path)
    meta = read_scenario_meta(path)
    if city is None:
        city = meta.city or None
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
            _cell_int(pfile, r, row, "arrival_time", MAX_HORIZON_S - 1),
        )
        for col, z in (("origin", req.origin), ("destination", req.destination)):
            city.zone_index(z, f"{pfile}, row {r}, column {col}")
        if row.get("time_slot"):
            slot = _cell_int(pfile, r, row, "time_slot")
            if slot != req.time // DECISION_INTERVAL_S:
                raise DataError(
                    f"{pfile}, row {r}, column time_slot: {slot} != arrival_time // 300 "
                    f"= {req.time // DECISION_INTERVAL_S}"
                )
        requests.append(req)
    if not requests:
        raise DataError(f"{pfile}: no requests (the file has a header but no rows)")
    vehicles = []
    for r, row in _read_csv(tfile, ["taxi_id", "start_pos", "arrival_time"]):
        v = Vehicle(
            _cell_int(tfile, r, row, "taxi_id"),
            _cell_int(tfile, r, row, "start_pos"),
            _cell_int(tfile, r, row, "arrival_time"),
        )
        city.zone_index(v.start, f"{tfile}, row {r}, column start_pos")
        vehicles.append(v)
    if not vehicles:
        raise DataError(f"{tfile}: no taxis (the file has a header but no rows)")
    check_sizes(len(requests), len(vehicles), horizon or meta.horizon or 1, str(path))
    if horizon is None:
        if meta.horizon is not None:
            horizon = meta.horizon
        else:
            horizon = default_horizon(max(q.time for q in requests))
    requests.sort(key=lambda q: (q.time, q.id))
    return Scenario(
        city,
        tuple(requests),
        tuple(vehicles),
        horizon,
        meta.name if meta.name is not None else path.name,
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
