"""Build a city folder from raw trip records (NYC TLC, Chicago taxi trips, or any CSV/parquet).

Why: the shipped matrices are the paper authors' derivation from trips we do not redistribute; a
user with the public trip records can rebuild (or re-scope) a city from them and compare it with the
shipped one (`modevolve.cities.compare`).

Out of core: every file is scanned lazily with polars; the rows are tagged and aggregated by the
streaming engine into small tables (drop counts per reason; trips per origin, destination and
whole-second duration), so months of trips (tens of millions of rows) never sit in memory at once.
Medians are exact: they are read off the per-pair duration histogram.

Output folder: `zones.csv`, `travel_time_peak.csv`, `od_frequency.csv` (the files of a shipped
city, so `load_city(folder)` works), `demand_profile.csv` (the share of pickups in each hour of
the day, for `DAY_P.._C..` scenarios), `trip_counts.csv` (kept trips per pair) and `build.json`
(inputs with sizes, column mapping, filters, counts read / kept / dropped per reason, observed and
filled pairs, these rules).

Rules (also written into `build.json`):

* Each record is tagged with the first reason in `DROP_REASONS` it fails, in that order:
  ``missing`` (pickup time, duration, origin or destination missing or unparseable),
  ``outside_zones`` (origin or destination not in the zone set), ``off_peak`` (pickup hour
  outside the peak window), ``weekend`` (only with ``weekdays=True``), ``intrazonal`` (origin ==
  destination; the shipped data have none), ``non_positive_duration``, ``too_short``
  (< ``min_seconds``), ``too_long`` (> ``max_seconds``), ``too_fast`` (distance / duration >
  ``max_speed_kmh``; only when a positive distance is known). The rest are *kept*.
* Durations are whole seconds (rounded): the resolution of both public sources. Chicago uses
  ``Trip Seconds`` (its timestamps are rounded to 15 minutes); NYC uses dropoff - pickup.
* The peak window ``"a-b"`` keeps pickup hours ``a <= h < b`` (``"22-6"`` wraps past midnight).
* ``od_frequency.csv``: kept trips of each pair / all kept trips (diagonal 0).
* ``demand_profile.csv``: ``hour,share,trips``: the trips picked up in each hour of the day / all
  of them, over every hour (not only the peak window), counting each record not dropped as
  ``missing`` or ``outside_zones`` (weekdays only with ``weekdays=True``; the later filters, peak
  and duration and speed, do not apply: such a trip was still a request at that hour).
* ``travel_time_peak.csv``: the median duration of the pair's kept trips when it has at least
  ``min_trips`` of them (an *observed* pair). Other pairs are *filled* with the shortest path over
  observed pairs (Floyd-Warshall on the matrix of observed medians); observed medians stay as
  measured. The diagonal is 0. A pair with no such path is an error (`DataError`): lower
  ``min_trips``, widen the peak window or add trip files.
"""

from __future__ import annotations

import csv
import glob
import json
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from modevolve.atomic import atomic_open, write_text_atomic
from modevolve.cities.city import BUILTIN_CITIES, MAX_ID, City, load_city
from modevolve.cities.profile import HOURS, PROFILE_FILE, profile_rows
from modevolve.errors import DataError
from modevolve.optional import unusable
from modevolve.userfiles import read_csv, sniff_text, whole_number

if TYPE_CHECKING:
    import polars as pl
    from polars.expr.whenthen import ChainedThen, Then

SOURCES: dict[str, dict[str, str]] = {
    "nyc-tlc": {
        "pickup": "tpep_pickup_datetime",
        "dropoff": "tpep_dropoff_datetime",
        "origin": "PULocationID",
        "destination": "DOLocationID",
        "miles": "trip_distance",
    },
    "chicago": {
        "pickup": "Trip Start Timestamp",
        "seconds": "Trip Seconds",
        "origin": "Pickup Community Area",
        "destination": "Dropoff Community Area",
        "miles": "Trip Miles",
    },
    "generic": {},
}
#: Peak window of each source when none is given: the paper's (NYC 12-22, Chicago 8-19).
DEFAULT_PEAK: dict[str, str] = {"nyc-tlc": "12-22", "chicago": "8-19", "generic": "0-24"}
#: Column roles: pickup time, then dropoff time or duration in seconds, zones, optional distance.
ROLES: dict[str, str] = {
    "pickup": "pickup date-time",
    "dropoff": "dropoff date-time (duration = dropoff - pickup, unless 'seconds' is mapped)",
    "seconds": "trip duration in seconds",
    "origin": "pickup zone id",
    "destination": "dropoff zone id",
    "miles": "trip distance in miles (optional, for the speed filter)",
    "km": "trip distance in km (optional, for the speed filter)",
}
#: Roles a source's defaults may miss in a file without an error (the distance is optional).
_OPTIONAL_DEFAULTS = frozenset({"miles", "km"})
DROP_REASONS: tuple[str, ...] = (
    "missing",
    "outside_zones",
    "off_peak",
    "weekend",
    "intrazonal",
    "non_positive_duration",
    "too_short",
    "too_long",
    "too_fast",
)
DATETIME_FORMATS: tuple[str, ...] = (
    "%Y-%m-%d %H:%M:%S%.f",
    "%Y-%m-%dT%H:%M:%S%.f",
    "%m/%d/%Y %I:%M:%S %p",
    "%m/%d/%Y %H:%M:%S",
    "%m/%d/%Y %H:%M",
)
_FORMATS = {".parquet": "parquet", ".pq": "parquet", ".csv": "csv"}
_KM_PER_MILE = 1.609344
_INSTALL = "pip install 'modevolve[data]'"


@dataclass(frozen=True)
class InputFile:
    """One trip file read by a build."""

    path: str
    bytes: int
    format: str


@dataclass
class BuildReport:
    """What `build_city` read, kept, dropped (per reason) and wrote; serialised to `build.json`."""

    out: Path
    source: str
    inputs: list[InputFile]
    columns: dict[str, str]
    zone_ids: list[int]
    filters: dict[str, Any]
    rows_read: int
    rows_kept: int
    dropped: dict[str, int]
    pairs_observed: int
    pairs_filled: int
    pairs_with_trips: int
    filled_pairs: list[tuple[int, int]]
    first_pickup: str | None
    last_pickup: str | None
    elapsed_s: float = 0.0
    trips_by_hour: list[int] = field(default_factory=list)
    city: City | None = field(default=None, repr=False, compare=False)

    @property
    def rows_dropped(self) -> int:
        return sum(self.dropped.values())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (everything but the loaded `city`)."""
        n = len(self.zone_ids)
        return {
            "tool": "modevolve data build",
            "version": _version(),
            "created": datetime.now(UTC).isoformat(timespec="seconds"),
            "out": str(self.out),
            "source": self.source,
            "inputs": [
                {"file": Path(f.path).name, "path": f.path, "bytes": f.bytes, "format": f.format}
                for f in self.inputs
            ],
            "columns": self.columns,
            "zones": self.zone_ids,
            "filters": self.filters,
            "rules": RULES,
            "period": {"first_pickup": self.first_pickup, "last_pickup": self.last_pickup},
            "counts": {
                "read": self.rows_read,
                "kept": self.rows_kept,
                "dropped": self.rows_dropped,
                "dropped_by_reason": self.dropped,
            },
            "pairs": {
                "total": n * (n - 1),
                "with_trips": self.pairs_with_trips,
                "observed": self.pairs_observed,
                "filled": self.pairs_filled,
                "filled_pairs": [f"{o}->{d}" for o, d in self.filled_pairs],
            },
            "demand_profile": {"trips_by_hour": self.trips_by_hour},
            "elapsed_s": round(self.elapsed_s, 3),
        }


RULES: dict[str, str] = {
    "drop_order": "each record counts once, under the first failing reason: "
    + ", ".join(DROP_REASONS),
    "duration": "whole seconds; 'seconds' column if mapped, else dropoff - pickup",
    "peak": "pickup hour h kept when start <= h < end (wrapping past midnight if start > end)",
    "od_frequency": "kept trips of the pair / all kept trips; intrazonal trips are dropped, "
    "so the diagonal is 0",
    "demand_profile": "pickups per hour of the day / all pickups, every hour, of the records "
    "not dropped as missing or outside_zones (weekdays only if asked)",
    "travel_time_peak": "median duration of the pair's kept trips if it has >= min_trips trips "
    "(observed); else shortest path over observed pairs (Floyd-Warshall on observed medians); "
    "diagonal 0; no path -> error",
}


def build_city(
    source: str,
    trips: Sequence[str | Path],
    zones: str | Path | Sequence[int],
    out: str | Path,
    *,
    peak: str | None = None,
    weekdays: bool = False,
    columns: Mapping[str, str] | None = None,
    min_trips: int = 5,
    max_speed_kmh: float = 100.0,
    min_seconds: float = 60.0,
    max_seconds: float = 3 * 3600.0,
    datetime_format: str | None = None,
    overwrite: bool = False,
) -> BuildReport:
    """Build a city folder `out` from trip files; return the report (also saved as `build.json`).

    `zones` is a zones file (`zone_id[,name]`, or the TLC lookup `LocationID,...,Zone,...`), a
    shipped city name (its zones and names), or zone ids (`"4,12,13"`, ranges `"1-77"`, or ints).
    `columns` maps roles (`ROLES`) to column names, over the source's defaults. See the module
    docstring for the filters and matrix rules. The written folder is checked with `load_city`.
    """
    started = time.perf_counter()
    key = source.strip().lower()
    if key not in SOURCES:
        raise DataError(f"unknown source {source!r}: use one of {', '.join(SOURCES)}")
    mapping = _column_mapping(key, columns or {})
    start_h, end_h = parse_peak(peak or DEFAULT_PEAK[key])
    _check_filters(min_trips, max_speed_kmh, min_seconds, max_seconds)
    zone_ids, zone_names = resolve_zones(zones)
    files = expand_trip_files(trips)
    out_dir = Path(out)
    _prepare_out(out_dir, overwrite)

    pl = _polars()
    frames = [
        _normalised_scan(f, mapping, explicit=set(columns or {}), fmt=datetime_format)
        for f in files
    ]
    tagged = _tag(
        pl.concat(frames, how="vertical"),
        zone_ids,
        (start_h, end_h),
        weekdays,
        min_seconds,
        max_seconds,
        max_speed_kmh,
    )
    reasons_q = tagged.group_by("reason").agg(pl.len().alias("rows"))
    kept = tagged.filter(pl.col("reason") == 0)
    hist_q = kept.group_by("o", "d", "seconds").agg(pl.len().alias("trips"))
    period_q = kept.select(
        pl.col("pickup").min().alias("first"), pl.col("pickup").max().alias("last")
    )
    unknown = [1 + DROP_REASONS.index(r) for r in ("missing", "outside_zones")]
    counted = ~pl.col("reason").is_in(unknown) & ~(pl.col("weekend") & pl.lit(weekdays))
    requests = tagged.filter(counted)  # not missing nor outside the zones
    hours_q = requests.group_by("hour").agg(pl.len().alias("trips"))
    try:
        reasons_df, hist_df, period_df, hours_df = pl.collect_all(
            [reasons_q, hist_q, period_q, hours_q], engine="streaming"
        )
    except pl.exceptions.PolarsError as exc:
        raise DataError(f"reading trip files failed: {_first_line(exc)}") from None
    except OSError as exc:
        raise DataError(f"reading trip files failed: {exc}") from None

    by_code = dict(zip(reasons_df["reason"].to_list(), reasons_df["rows"].to_list(), strict=True))
    dropped = {name: int(by_code.get(i + 1, 0)) for i, name in enumerate(DROP_REASONS)}
    rows_kept = int(by_code.get(0, 0))
    rows_read = rows_kept + sum(dropped.values())
    if rows_kept == 0:
        why = ", ".join(f"{k} {v}" for k, v in dropped.items() if v)
        raise DataError(f"no trips left after filtering: read {rows_read} rows ({why or 'none'})")

    counts, median_s = pair_medians(
        hist_df["o"].to_numpy(),
        hist_df["d"].to_numpy(),
        hist_df["seconds"].to_numpy(),
        hist_df["trips"].to_numpy(),
        zone_ids,
    )
    travel, filled = fill_travel_times(median_s, counts, min_trips, zone_ids)
    od = counts / counts.sum()

    out_dir.mkdir(parents=True, exist_ok=True)
    _write_zones(out_dir / "zones.csv", zone_ids, zone_names)
    _write_matrix(out_dir / "travel_time_peak.csv", zone_ids, travel)
    _write_matrix(out_dir / "od_frequency.csv", zone_ids, od)
    _write_matrix(out_dir / "trip_counts.csv", zone_ids, counts, as_int=True)
    by_hour = dict(zip(hours_df["hour"].to_list(), hours_df["trips"].to_list(), strict=True))
    trips_by_hour = [int(by_hour.get(h, 0)) for h in range(HOURS)]
    _write_profile(out_dir / PROFILE_FILE, trips_by_hour)

    first, last = period_df["first"][0], period_df["last"][0]
    n = len(zone_ids)
    off = ~np.eye(n, dtype=bool)
    report = BuildReport(
        out=out_dir,
        source=key,
        inputs=[InputFile(str(f), f.stat().st_size, _FORMATS[f.suffix.lower()]) for f in files],
        columns=mapping,
        zone_ids=list(zone_ids),
        filters={
            "peak": f"{start_h}-{end_h}",
            "weekdays_only": weekdays,
            "min_seconds": min_seconds,
            "max_seconds": max_seconds,
            "max_speed_kmh": max_speed_kmh,
            "min_trips": min_trips,
        },
        rows_read=rows_read,
        rows_kept=rows_kept,
        dropped=dropped,
        pairs_observed=int((off & ~filled).sum()),
        pairs_filled=int(filled.sum()),
        pairs_with_trips=int((counts > 0).sum()),
        filled_pairs=[(zone_ids[i], zone_ids[j]) for i, j in zip(*np.nonzero(filled), strict=True)],
        first_pickup=None if first is None else first.isoformat(sep=" "),
        last_pickup=None if last is None else last.isoformat(sep=" "),
        trips_by_hour=trips_by_hour,
    )
    report.elapsed_s = time.perf_counter() - started
    write_text_atomic(out_dir / "build.json", json.dumps(report.to_dict(), indent=2) + "\n")
    report.city = load_city(out_dir)
    return report


def parse_peak(text: str) -> tuple[int, int]:
    """Parse a peak window `"12-22"` into (start hour, end hour), end exclusive; 0-24 = all day."""
    parts = text.replace(" ", "").split("-")
    try:
        start, end = (int(p) for p in parts)
    except ValueError:
        raise DataError(f"peak {text!r}: expected START-END hours, like 12-22") from None
    if not (0 <= start <= 23 and 1 <= end <= 24) or start == end:
        raise DataError(
            f"peak {text!r}: hours must satisfy 0 <= START <= 23, 1 <= END <= 24, START != END"
        )
    return start, end


def resolve_zones(spec: str | Path | Sequence[int]) -> tuple[list[int], list[str]]:
    """Zone ids and names from a zones file, a shipped city name, or a list / text of zone ids."""
    if not isinstance(spec, str | Path):
        given = [int(z) for z in spec]
        return _check_zone_ids(given, "zones"), [str(z) for z in given]
    text = str(spec).strip()
    path = Path(text).expanduser()
    if path.is_file():
        return _read_zones_file(path)
    if text.lower() in BUILTIN_CITIES:
        city = load_city(text)
        return list(city.zone_ids), list(city.zone_names)
    ids: list[int] = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        lo, sep, hi = part.partition("-")
        try:
            ids.extend(range(int(lo), int(hi) + 1) if sep else [int(part)])
        except ValueError:
            known = ", ".join(BUILTIN_CITIES)
            raise DataError(
                f"zones {text!r}: not a file, a shipped city ({known}) nor zone ids like 4,12,13"
            ) from None
    return _check_zone_ids(ids, f"zones {text!r}"), [str(z) for z in ids]


def expand_trip_files(trips: Iterable[str | Path]) -> list[Path]:
    """Files from paths, glob patterns and folders (their .parquet / .csv files), in order."""
    found: list[Path] = []
    for entry in trips:
        text = str(Path(entry).expanduser())
        if any(c in text for c in "*?["):
            matches = [Path(m) for m in sorted(glob.glob(text, recursive=True))]
            if not matches:
                raise DataError(f"trip files {text!r}: the pattern matches no file")
        elif Path(text).is_dir():
            matches = sorted(p for p in Path(text).iterdir() if p.suffix.lower() in _FORMATS)
            if not matches:
                raise DataError(f"trip files {text!r}: the folder has no .parquet or .csv file")
        elif Path(text).is_file():
            matches = [Path(text)]
        else:
            raise DataError(f"trip file {text!r}: file not found")
        for m in matches:
            if m.suffix.lower() not in _FORMATS:
                raise DataError(f"trip file {str(m)!r}: unknown format (expected .parquet or .csv)")
            if m not in found:
                found.append(m)
    if not found:
        raise DataError("no trip files given")
    return found


def pair_medians(
    origins: np.ndarray,
    destinations: np.ndarray,
    seconds: np.ndarray,
    trips: np.ndarray,
    zone_ids: Sequence[int],
) -> tuple[np.ndarray, np.ndarray]:
    """Trip counts and exact median durations per pair from a (o, d, seconds) -> trips histogram.

    The median of an even count is the mean of the two middle durations; pairs without trips get
    NaN. Rows whose zones are not in `zone_ids` are ignored.
    """
    n = len(zone_ids)
    pos = {z: i for i, z in enumerate(zone_ids)}
    counts = np.zeros((n, n))
    median = np.full((n, n), np.nan)
    if len(trips) == 0:
        return counts, median
    oi = np.array([pos.get(int(z), -1) for z in origins])
    di = np.array([pos.get(int(z), -1) for z in destinations])
    ok = (oi >= 0) & (di >= 0)
    pair = oi[ok] * n + di[ok]
    sec = np.asarray(seconds, dtype=float)[ok]
    cnt = np.asarray(trips, dtype=np.int64)[ok]
    order = np.lexsort((sec, pair))
    pair, sec, cnt = pair[order], sec[order], cnt[order]
    starts = np.flatnonzero(np.r_[True, pair[1:] != pair[:-1]])
    ends = np.r_[starts[1:], len(pair)]
    for s, e in zip(starts, ends, strict=True):
        cum = np.cumsum(cnt[s:e])
        total = int(cum[-1])
        low = sec[s + np.searchsorted(cum, (total + 1) // 2)]
        high = sec[s + np.searchsorted(cum, total // 2 + 1)]
        i, j = divmod(int(pair[s]), n)
        counts[i, j] = total
        median[i, j] = (low + high) / 2
    return counts, median


def fill_travel_times(
    median_s: np.ndarray, counts: np.ndarray, min_trips: int, zone_ids: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Travel-time matrix and mask of filled pairs (the sparse-pair rule, module docstring)."""
    n = len(zone_ids)
    off = ~np.eye(n, dtype=bool)
    observed = off & (counts >= min_trips) & np.isfinite(median_s)
    dist = np.where(observed, median_s, np.inf)
    np.fill_diagonal(dist, 0.0)
    for k in range(n):
        dist = np.minimum(dist, dist[:, k : k + 1] + dist[k : k + 1, :])
    travel = np.where(observed, median_s, dist)
    np.fill_diagonal(travel, 0.0)
    missing = np.argwhere(~np.isfinite(travel))
    if len(missing):
        pairs = ", ".join(f"{zone_ids[i]}->{zone_ids[j]}" for i, j in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise DataError(
            f"no travel time for {len(missing)} zone pairs ({pairs}{more}): fewer than "
            f"min_trips={min_trips} kept trips and no path through well-observed pairs; "
            "lower --min-trips, widen --peak or add trip files"
        )
    return travel, off & ~observed


def _polars() -> Any:
    """The `polars` module, or a one-line DataError (missing, or installed but broken)."""
    why = unusable("polars", "building cities from trip records needs polars", _INSTALL)
    if why is not None:
        raise DataError(why)
    import polars as pl  # optional extra

    return pl


def _version() -> str:
    try:
        return metadata.version("modevolve")
    except metadata.PackageNotFoundError:
        return "unknown"


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]


def _column_mapping(source: str, columns: Mapping[str, str]) -> dict[str, str]:
    unknown = sorted(set(columns) - set(ROLES))
    if unknown:
        raise DataError(f"unknown column role {unknown[0]!r}: use one of {', '.join(ROLES)}")
    mapping = {**SOURCES[source], **columns}
    if "km" in columns and "miles" not in columns:
        mapping.pop("miles", None)
    if "dropoff" in columns and "seconds" not in columns:
        mapping.pop("seconds", None)  # an explicit dropoff column replaces a default duration
    needed = [r for r in ("pickup", "origin", "destination") if r not in mapping]
    if not ("seconds" in mapping or "dropoff" in mapping):
        needed.append("dropoff or seconds")
    if needed:
        raise DataError(
            f"source {source!r}: map the column of {', '.join(needed)} with --column ROLE=NAME"
        )
    return mapping


def _check_filters(min_trips: int, max_speed: float, min_s: float, max_s: float) -> None:
    if min_trips < 1:
        raise DataError(f"min_trips must be at least 1, got {min_trips}")
    if not max_speed > 0:
        raise DataError(f"max_speed_kmh must be positive, got {max_speed}")
    if not (0 <= min_s < max_s) or not math.isfinite(max_s):
        raise DataError(f"need 0 <= min_seconds < max_seconds, got {min_s} and {max_s}")


def _check_zone_ids(ids: list[int], where: str) -> list[int]:
    if len(set(ids)) != len(ids):
        raise DataError(f"{where}: duplicate zone ids")
    if len(ids) < 2:
        raise DataError(f"{where}: a city needs at least 2 zones, found {len(ids)}")
    return ids


def _read_zones_file(path: Path) -> tuple[list[int], list[str]]:
    rows = [r for r in read_csv(path) if r and any(c.strip() for c in r)]
    if not rows:
        raise DataError(f"{path}: zones file is empty")
    header = [h.strip().lower() for h in rows[0]]
    id_col = next((header.index(h) for h in ("zone_id", "locationid") if h in header), None)
    if id_col is None:
        raise DataError(f"{path}, row 1: need a 'zone_id' (or TLC 'LocationID') column")
    name_col = next((header.index(h) for h in ("name", "zone") if h in header), None)
    ids, names = [], []
    for r, row in enumerate(rows[1:], start=2):
        if len(row) <= id_col:
            raise DataError(f"{path}, row {r}: no zone id (expected {len(header)} fields)")
        ids.append(
            whole_number(row[id_col], f"{path}, row {r}, column {header[id_col]}", 0, MAX_ID)
        )
        name = row[name_col].strip() if name_col is not None and len(row) > name_col else ""
        names.append(name or str(ids[-1]))
    return _check_zone_ids(ids, str(path)), names


def _prepare_out(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise DataError(f"--out {out}: exists and is not a folder")
    ours = ("zones.csv", "travel_time_peak.csv", "od_frequency.csv", "build.json")
    if not overwrite and any((out / f).exists() for f in ours):
        raise DataError(f"--out {out}: already holds a city; pass --force to overwrite it")


def _normalised_scan(
    file: Path, mapping: Mapping[str, str], explicit: set[str], fmt: str | None
) -> pl.LazyFrame:
    """A lazy frame of one file with the canonical columns pickup, seconds, o, d, km."""
    import polars as pl  # optional extra

    kind = _FORMATS[file.suffix.lower()]
    if kind == "csv":
        sniff_text(file)
    try:
        lf = pl.scan_parquet(file) if kind == "parquet" else pl.scan_csv(file, infer_schema=False)
        schema = lf.collect_schema()
    except (pl.exceptions.PolarsError, OSError) as exc:
        raise DataError(f"{file}: cannot read as {kind}: {_first_line(exc)}") from None
    roles: dict[str, str] = {}
    for role, col in mapping.items():
        if col in schema:
            roles[role] = col
        elif role in explicit or role not in _OPTIONAL_DEFAULTS:
            cols = ", ".join(schema.names()[:12])
            raise DataError(f"{file}: missing column {col!r} ({role}); columns are: {cols}")
    formats = (fmt, *DATETIME_FORMATS) if fmt else DATETIME_FORMATS
    pickup = _datetime(file, roles["pickup"], schema[roles["pickup"]], formats)
    if "seconds" in roles:
        seconds = _number(file, roles["seconds"], schema[roles["seconds"]])
    else:
        drop = _datetime(file, roles["dropoff"], schema[roles["dropoff"]], formats)
        seconds = (drop - pickup).dt.total_milliseconds() / 1000.0
    if "miles" in roles:
        km = _number(file, roles["miles"], schema[roles["miles"]]) * _KM_PER_MILE
    elif "km" in roles:
        km = _number(file, roles["km"], schema[roles["km"]])
    else:
        km = pl.lit(None, dtype=pl.Float64)
    return lf.select(
        pickup.alias("pickup"),
        seconds.round().alias("seconds"),
        _zone(file, roles["origin"], schema[roles["origin"]]).alias("o"),
        _zone(file, roles["destination"], schema[roles["destination"]]).alias("d"),
        km.alias("km"),
    )


def _datetime(file: Path, col: str, dtype: Any, formats: Sequence[str]) -> pl.Expr:
    import polars as pl  # optional extra

    expr = pl.col(col)
    if isinstance(dtype, pl.Datetime):
        if dtype.time_zone is not None:
            expr = expr.dt.replace_time_zone(None)
        return expr.cast(pl.Datetime("us"))
    if dtype == pl.String:
        text = expr.str.strip_chars()
        return pl.coalesce([text.str.to_datetime(f, strict=False, time_unit="us") for f in formats])
    raise DataError(f"{file}: column {col!r} is {dtype}, expected a date-time or text")


def _number(file: Path, col: str, dtype: Any) -> pl.Expr:
    import polars as pl  # optional extra

    expr = pl.col(col)
    if dtype.is_numeric():
        return expr.cast(pl.Float64)
    if dtype == pl.String:
        text = expr.str.strip_chars().str.replace_all(",", "", literal=True)
        return text.str.strip_chars_start("$").cast(pl.Float64, strict=False)
    if dtype == pl.Null:
        return pl.lit(None, dtype=pl.Float64)
    raise DataError(f"{file}: column {col!r} is {dtype}, expected numbers")


def _zone(file: Path, col: str, dtype: Any) -> pl.Expr:
    import polars as pl  # optional extra

    if dtype.is_integer():
        return pl.col(col).cast(pl.Int64)
    value = _number(file, col, dtype)
    return pl.when(value.is_finite() & (value == value.round())).then(value).cast(pl.Int64)


def _tag(
    lf: pl.LazyFrame,
    zone_ids: Sequence[int],
    peak: tuple[int, int],
    weekdays: bool,
    min_s: float,
    max_s: float,
    max_kmh: float,
) -> pl.LazyFrame:
    """Add `reason`: 0 for a kept trip, else 1 + the index of its first failing `DROP_REASONS`;
    and the pickup's `hour` of the day and whether it is on a `weekend` (the demand profile)."""
    import polars as pl  # optional extra

    col = pl.col
    start, end = peak
    # Naive microsecond time stamps: integer arithmetic is several times faster than dt.hour().
    micros = col("pickup").cast(pl.Int64)
    hour = (micros // 3_600_000_000) % 24
    weekday = (micros // 86_400_000_000 + 3) % 7  # 1970-01-01 was a Thursday; Monday = 0
    in_peak = (hour >= start) & (hour < end) if start < end else (hour >= start) | (hour < end)
    checks = {
        "missing": pl.any_horizontal(col(c).is_null() for c in ("pickup", "seconds", "o", "d"))
        | col("seconds").is_nan(),
        "outside_zones": ~(col("o").is_in(list(zone_ids)) & col("d").is_in(list(zone_ids))),
        "off_peak": ~in_peak,
        "weekend": weekday >= 5 if weekdays else pl.lit(False),
        "intrazonal": col("o") == col("d"),
        "non_positive_duration": col("seconds") <= 0,
        "too_short": col("seconds") < min_s,
        "too_long": col("seconds") > max_s,
        "too_fast": (col("km") > 0) & (col("km") * 3600.0 / col("seconds") > max_kmh),
    }
    chain: Then | ChainedThen = pl.when(checks[DROP_REASONS[0]]).then(pl.lit(1, dtype=pl.UInt8))
    for i, name in enumerate(DROP_REASONS[1:], start=2):
        chain = chain.when(checks[name]).then(pl.lit(i, dtype=pl.UInt8))
    reason = chain.otherwise(pl.lit(0, dtype=pl.UInt8))
    return lf.with_columns(
        reason.alias("reason"), hour.alias("hour"), (weekday >= 5).alias("weekend")
    )


def _fmt(value: float) -> str:
    return repr(float(value))


def _write_zones(path: Path, zone_ids: Sequence[int], names: Sequence[str]) -> None:
    with atomic_open(path, newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(["zone_id", "name"])
        writer.writerows(zip(zone_ids, names, strict=True))


def _write_profile(path: Path, trips_by_hour: list[int]) -> None:
    with atomic_open(path, newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(["hour", "share", "trips"])
        for hour, share, trips in profile_rows(trips_by_hour):
            writer.writerow([hour, _fmt(share), trips])


def _write_matrix(
    path: Path, zone_ids: Sequence[int], matrix: np.ndarray, as_int: bool = False
) -> None:
    with atomic_open(path, newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(["", *zone_ids])
        for z, row in zip(zone_ids, matrix, strict=True):
            writer.writerow([z, *(str(int(v)) if as_int else _fmt(v) for v in row)])
