"""The on-disk cache of trained RL baselines: where it is, its keys, and city checks."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np

from modevolve.atomic import write_text_atomic
from modevolve.cities import City, load_city
from modevolve.errors import DataError


class _Saveable(Protocol):
    def save(self, path: Path) -> Any: ...


M = TypeVar("M", bound=_Saveable)


def cache_root() -> Path:
    """`$MODEVOLVE_CACHE` or `~/.cache/modevolve`."""
    return Path(os.environ.get("MODEVOLVE_CACHE", "~/.cache/modevolve")).expanduser()


def cache_dir_of(cache_dir: str | Path | None, name: str) -> str | Path | None:
    """`cache_root() / name` for `"default"`, else `cache_dir` as given (None: no cache)."""
    return cache_root() / name if cache_dir == "default" else cache_dir


def city_fingerprint(city: City) -> str:
    """Hash of a city's zones and matrices (a cached table must match its city)."""
    h = hashlib.sha256()
    h.update(np.asarray(city.zone_ids, dtype=np.int64).tobytes())
    h.update(np.ascontiguousarray(city.tt, dtype=np.int64).tobytes())
    h.update(np.ascontiguousarray(city.od_frequency, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def cache_path(
    city: City, settings: Any, seed: int, cache_dir: str | Path | None, suffix: str
) -> Path | None:
    """The cache file of (city, dataclass `settings`, seed) in `cache_dir` (None: no cache)."""
    if not cache_dir:
        return None
    blob = json.dumps([city_fingerprint(city), asdict(settings), seed], sort_keys=True)
    key = f"{city.name}-{hashlib.sha256(blob.encode()).hexdigest()[:16]}"
    return Path(cache_dir) / f"{key}{suffix}"


def check_city(what: str, trained_city: str, zone_ids: Sequence[int], city: City) -> None:
    """Raise DataError unless a model trained on `trained_city` (`zone_ids`) fits `city`."""
    if zone_ids != city.zone_ids:
        raise DataError(f"{what} was trained for city {trained_city!r}, not {city.name!r}")


def artifact_path(path: str | Path, suffix: str) -> Path:
    """`path` with `suffix`, its folder created: where a trained model is written."""
    out = Path(path).with_suffix(suffix)
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def write_meta(path: Path, method: str, model: Any, **fields: Any) -> None:
    """The metadata of the trained `model` (city, `fields`, seed, training time, settings and its
    own `meta`), beside its file `path` with suffix .json."""
    meta = {
        "method": method,
        "city": model.city,
        **fields,
        "seed": model.seed,
        "train_s": model.train_s,
        "settings": asdict(model.settings),
        **model.meta,
    }
    write_text_atomic(path.with_suffix(".json"), json.dumps(meta, indent=2) + "\n")


def read_meta(path: Path, what: str) -> dict[str, Any]:
    """The .json metadata of the model file `path`; DataError naming `what` if either is missing."""
    meta_file = path.with_suffix(".json")
    if not path.is_file() or not meta_file.is_file():
        raise DataError(f"{path}: {what} not found")
    meta: dict[str, Any] = json.loads(meta_file.read_text(encoding="utf-8"))
    return meta


def as_city(city: City | str) -> City:
    """`city`, loaded first when it is a name or folder."""
    return load_city(city) if isinstance(city, str) else city


def tail_mean(values: Sequence[float]) -> float:
    """The mean of the last fifth of a training curve (at least one value; 0.0 when empty)."""
    tail = values[-max(1, len(values) // 5) :] if values else [0.0]
    return float(np.mean(tail))


def load_or_train_model(
    path: Path | None, load: Callable[[Path], M], train: Callable[[], M], *, meta: bool = False
) -> M:
    """The model cached at `path` (with its .json beside it where `meta`), else `train()`'s,
    written to `path` (None: no cache)."""
    if path is not None and path.is_file() and (not meta or path.with_suffix(".json").is_file()):
        return load(path)
    model = train()
    if path is not None:
        model.save(path)
    return model
