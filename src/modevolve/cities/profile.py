"""A city's time-of-day demand profile: the share of a day's requests in each of its 24 hours.

Why: a `DAY_P.._C..` scenario draws each request's hour by these shares (then a second uniform
within the hour), so a simulated day has a night trough and rush hours instead of uniform times.
The file is `demand_profile.csv` in the city folder (`hour,share`, hours 0..23 once each, shares
non-negative and summing to 1 within 1e-3; they are renormalised). The shipped profiles are
documented in `data/README.md`; `modevolve data build` writes one from trip records.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

from modevolve.cities.city import BUILTIN_CITIES, City
from modevolve.errors import DataError
from modevolve.userfiles import finite_number, read_csv, whole_number

PROFILE_FILE = "demand_profile.csv"
HOURS = 24
#: How far the shares of a profile file may sum from 1 (rounding in the file).
SUM_TOLERANCE = 1e-3


def profile_file(city: City) -> Path:
    """Where the profile of `city` lives: its package folder or the folder it was loaded from."""
    if city.source.startswith("builtin:"):
        key = city.source.removeprefix("builtin:")
        folder, _ = BUILTIN_CITIES[key]
        root = resources.files("modevolve.cities") / "data" / folder
        return Path(str(root)) / PROFILE_FILE
    return Path(city.source) / PROFILE_FILE


def demand_profile(city: City) -> tuple[float, ...]:
    """The 24 hourly shares of `city` (summing to 1); a `DataError` when it has none."""
    file = profile_file(city)
    if not file.is_file():
        raise DataError(
            f"city {city.name!r} has no {PROFILE_FILE} (24 hourly shares of requests), which a "
            "DAY_P.._C.. scenario needs; `modevolve data build` writes one from trip records"
        )
    return read_profile(file)


def read_profile(file: Path) -> tuple[float, ...]:
    """Read and check a `hour,share` file; every error names the file and row."""
    rows = [r for r in read_csv(file) if r and any(c.strip() for c in r)]
    header = [h.strip() for h in rows[0]] if rows else []
    if header[:2] != ["hour", "share"]:
        raise DataError(f"{file}, row 1: the header must be 'hour,share', got {header}")
    shares: dict[int, float] = {}
    for r, row in enumerate(rows[1:], start=2):
        if len(row) < 2:
            raise DataError(f"{file}, row {r}: expected 2 fields (hour,share), got {len(row)}")
        hour = whole_number(row[0], f"{file}, row {r}, column hour", 0, HOURS - 1, "hour")
        if hour in shares:
            raise DataError(f"{file}, row {r}, column hour: hour {hour} appears twice")
        share = finite_number(row[1], f"{file}, row {r}, column share")
        if share < 0:
            raise DataError(f"{file}, row {r}, column share: {share} is negative")
        shares[hour] = share
    missing = [h for h in range(HOURS) if h not in shares]
    if missing:
        raise DataError(f"{file}: no share for hour(s) {', '.join(map(str, missing))}")
    total = math.fsum(shares.values())
    if abs(total - 1.0) > SUM_TOLERANCE:
        raise DataError(f"{file}: the shares sum to {total:.6f}, not 1")
    return tuple(shares[h] / total for h in range(HOURS))


def profile_rows(counts: list[int]) -> list[tuple[int, float, int]]:
    """(hour, share, trips) rows of a profile from 24 trip counts (`data build`)."""
    total = sum(counts)
    if len(counts) != HOURS or total <= 0:
        raise DataError(f"a profile needs {HOURS} trip counts with a positive total")
    return [(h, c / total, c) for h, c in enumerate(counts)]
