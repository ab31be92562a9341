"""The `City`: 19 (or any number of) zones, a travel-time matrix and an OD frequency.

A city folder holds `zones.csv` (`zone_id,name`), `travel_time_peak.csv` and `od_frequency.csv`
(square matrices: first column the origin zone id, header the destination zone ids). The two shipped
cities come from the paper's public release (see `data/LICENSE-authors.txt`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from modevolve.errors import DataError
from modevolve.userfiles import finite_number, plain, read_csv, whole_number

#: Zone, passenger and taxi ids are whole numbers in [0, MAX_ID].
MAX_ID = 2**31 - 1
#: The longest travel time between two zones: one week, in seconds.
MAX_TRAVEL_S = 7 * 24 * 3600

BUILTIN_CITIES: dict[str, tuple[str, str]] = {
    "nyc": ("nyc", "Downtown Manhattan (NYC TLC zones below 14th Street)"),
    "chicago": ("chicago", "Central Chicago (Loop and 18 neighbouring community areas)"),
}
_ALIASES = {
    "manhattan": "nyc",
    "nyc_downtown": "nyc",
    "chicago_central": "chicago",
    "chi": "chicago",
}


@dataclass(frozen=True, eq=False)
class City:
    """A zone set with its matrices. Matrices are indexed by zone *index* (position in `zone_ids`).

    `travel_time` holds the matrix as read (seconds, float); `tt` holds it cast to int seconds, as
    the paper's released code does, and is what the simulator and the dispatchers use.
    """

    name: str
    zone_ids: tuple[int, ...]
    zone_names: tuple[str, ...]
    travel_time: np.ndarray
    od_frequency: np.ndarray
    source: str = ""
    description: str = ""
    tt: np.ndarray = field(init=False, repr=False)
    index: dict[int, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.zone_ids)
        if len(set(self.zone_ids)) != n:
            raise DataError(f"{self.name}: duplicate zone ids in {self.zone_ids}")
        for label, m in (("travel time", self.travel_time), ("OD frequency", self.od_frequency)):
            if m.shape != (n, n):
                raise DataError(f"{self.name}: {label} matrix is {m.shape}, expected {(n, n)}")
        tt = np.floor(self.travel_time).astype(np.int64)
        for arr in (self.travel_time, self.od_frequency, tt):
            arr.setflags(write=False)
        object.__setattr__(self, "tt", tt)
        object.__setattr__(self, "index", {z: i for i, z in enumerate(self.zone_ids)})

    @property
    def n_zones(self) -> int:
        return len(self.zone_ids)

    def zone_index(self, zone_id: int, where: str = "") -> int:
        """Index of a zone id, or a `DataError` naming the unknown zone and where it came from."""
        try:
            return self.index[int(zone_id)]
        except (KeyError, ValueError, TypeError):
            at = f"{where}: " if where else ""
            raise DataError(
                f"{at}unknown zone {zone_id!r} for city {self.name!r} "
                f"(zones: {', '.join(map(str, self.zone_ids))})"
            ) from None

    def travel_seconds(self, origin_id: int, destination_id: int) -> int:
        """Integer travel time in seconds between two zone ids."""
        return int(self.tt[self.index[origin_id], self.index[destination_id]])

    def stats(self) -> dict[str, float | str]:
        """Summary statistics of the off-diagonal travel times and of the OD frequency."""
        off = ~np.eye(self.n_zones, dtype=bool)
        t = self.travel_time[off]
        f = self.od_frequency
        top = np.unravel_index(np.argmax(f), f.shape)
        return {
            "zones": self.n_zones,
            "tt_min_s": float(t.min()),
            "tt_mean_s": float(t.mean()),
            "tt_median_s": float(np.median(t)),
            "tt_max_s": float(t.max()),
            "tt_asymmetry_mean_s": float(np.abs(self.travel_time - self.travel_time.T)[off].mean()),
            "od_pairs_positive": int((f > 0).sum()),
            "od_top_pair": f"{self.zone_ids[top[0]]}->{self.zone_ids[top[1]]}",
            "od_top_share": float(f[top]),
            "od_intrazonal_share": float(np.trace(f)),
        }


def load_city(name_or_path: str | Path) -> City:
    """Load a shipped city by name (`nyc`, `chicago`) or a city folder; validate everything."""
    key = str(name_or_path).lower()
    key = _ALIASES.get(key, key)
    if key in BUILTIN_CITIES:
        folder, desc = BUILTIN_CITIES[key]
        root = resources.files("modevolve.cities") / "data" / folder
        with resources.as_file(root) as path:
            return _read_city_folder(Path(path), key, desc, source=f"builtin:{key}")
    path = Path(name_or_path)
    if not path.is_dir():
        known = ", ".join(BUILTIN_CITIES)
        raise DataError(f"unknown city {str(name_or_path)!r}: not one of {known} nor a folder")
    return _read_city_folder(path, path.name, f"city folder {path}", source=str(path.resolve()))


def builtin_instance_dir(city: str) -> Path:
    """Folder of the released P65_C80_T600 instance of a shipped city (the paper's S2)."""
    key = _ALIASES.get(city.lower(), city.lower())
    if key not in BUILTIN_CITIES:
        raise DataError(f"no released instance for city {city!r}")
    root = resources.files("modevolve.cities") / "data" / key / "instance_P65_C80_T600"
    return Path(str(root))


def _read_city_folder(path: Path, name: str, description: str, source: str) -> City:
    zones_file = path / "zones.csv"
    zone_ids, names = _read_zones(zones_file)
    tt = _read_matrix(path / "travel_time_peak.csv", zone_ids)
    od = _read_matrix(path / "od_frequency.csv", zone_ids)
    _check_travel_time(path / "travel_time_peak.csv", tt, zone_ids)
    od = _check_od(path / "od_frequency.csv", od, zone_ids)
    return City(name, tuple(zone_ids), tuple(names), tt, od, source=source, description=description)


def _open_rows(file: Path) -> list[list[str]]:
    rows = [row for row in read_csv(file) if row and any(c.strip() for c in row)]
    if not rows:
        raise DataError(f"{file}: file is empty")
    return rows


def _parse_int(text: str, file: Path, row: int, column: str) -> int:
    return whole_number(text, f"{file}, row {row}, column {column}", 0, MAX_ID)


def _read_zones(file: Path) -> tuple[list[int], list[str]]:
    rows = _open_rows(file)
    header = [h.strip() for h in rows[0]]
    if header[:1] != ["zone_id"]:
        raise DataError(f"{file}, row 1: header must start with 'zone_id', got {rows[0]!r}")
    ids, names = [], []
    for r, row in enumerate(rows[1:], start=2):
        zid = _parse_int(row[0], file, r, "zone_id")
        if zid in ids:
            raise DataError(f"{file}, row {r}, column zone_id: duplicate zone {zid}")
        ids.append(zid)
        names.append(row[1].strip() if len(row) > 1 else str(zid))
    if len(ids) < 2:
        raise DataError(f"{file}: a city needs at least 2 zones, found {len(ids)}")
    return ids, names


def _read_matrix(file: Path, zone_ids: list[int]) -> np.ndarray:
    """Read a zone x zone matrix; reorder to `zone_ids`; every error names row and column."""
    rows = _open_rows(file)
    header = rows[0]
    cols = [_parse_int(h, file, 1, f"{c + 2}") for c, h in enumerate(header[1:])]
    n = len(zone_ids)
    known = set(zone_ids)
    for c, z in enumerate(cols):
        if z not in known:
            raise DataError(f"{file}, row 1, column {c + 2}: unknown zone {z} (not in zones.csv)")
    if len(cols) != n or len(set(cols)) != n:
        raise DataError(f"{file}: header has {len(cols)} destination zones, zones.csv has {n}")
    body = rows[1:]
    if len(body) != n:
        raise DataError(
            f"{file}: matrix is not square: {len(body)} rows x {len(cols)} columns "
            f"(expected {n} x {n})"
        )
    out = np.full((n, n), np.nan)
    seen: set[int] = set()
    pos = {z: i for i, z in enumerate(zone_ids)}
    for r, row in enumerate(body, start=2):
        origin = _parse_int(row[0], file, r, "1")
        if origin not in known:
            raise DataError(f"{file}, row {r}, column 1: unknown zone {origin} (not in zones.csv)")
        if origin in seen:
            raise DataError(f"{file}, row {r}, column 1: zone {origin} appears twice")
        seen.add(origin)
        if len(row) - 1 != n:
            raise DataError(
                f"{file}, row {r}: matrix is not square: {len(row) - 1} values, expected {n}"
            )
        for c, text in enumerate(row[1:]):
            where = f"{file}, row {r}, column {c + 2} (zone {cols[c]})"
            out[pos[origin], pos[cols[c]]] = finite_number(text, where)
    return out


def _check_travel_time(file: Path, tt: np.ndarray, zone_ids: list[int]) -> None:
    bad = ~np.isfinite(tt) | (tt < 0) | (tt > MAX_TRAVEL_S)
    for i, j in zip(*np.nonzero(bad), strict=True):
        raise DataError(
            f"{file}: travel time {zone_ids[i]}->{zone_ids[j]} is {plain(tt[i, j])}; "
            f"it must be finite and non-negative, at most {MAX_TRAVEL_S} s (one week)"
        )
    for i in range(len(zone_ids)):
        if tt[i, i] != 0:
            raise DataError(
                f"{file}: diagonal entry {zone_ids[i]}->{zone_ids[i]} is {plain(tt[i, i])}; "
                "must be 0"
            )


def _check_od(file: Path, od: np.ndarray, zone_ids: list[int]) -> np.ndarray:
    for i, j in zip(*np.nonzero(~np.isfinite(od) | (od < 0)), strict=True):
        raise DataError(
            f"{file}: OD frequency {zone_ids[i]}->{zone_ids[j]} is {plain(od[i, j])}; "
            "it must be finite and non-negative"
        )
    total = float(od.sum())
    if not total > 0 or not math.isfinite(total):
        raise DataError(f"{file}: OD frequencies sum to {plain(total)}; need a positive total")
    normalised: np.ndarray = od / total
    return normalised
