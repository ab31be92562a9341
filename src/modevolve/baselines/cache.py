"""The on-disk cache of trained RL baselines: where it is, its keys, and city checks.

A cached model is keyed by city, settings and seed and by its `versions`: the method's training
version (`TRAINING_VERSION` of its module, bumped whenever its training code changes; a test
holds a hash of that code) and the versions of Python and the libraries its training uses. The
same versions are written into its .json metadata; an entry whose metadata names other versions
is retrained, never used.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np

from modevolve.atomic import write_text_atomic
from modevolve.cities import City, load_city
from modevolve.errors import DataError
from modevolve.provenance import library_versions
from modevolve.userfiles import read_json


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


#: The cache's subfolder of each method and the suffix of its model files.
CACHE_KINDS = {"full_rl": ".npz", "rl_seq": ".pt"}


def training_versions(training_version: int, libraries: tuple[str, ...]) -> dict[str, Any]:
    """What a trained model depends on besides its inputs: the method's training version and the
    versions of Python and `libraries` (part of the cache key and of the metadata)."""
    return {"training_version": training_version, **library_versions(libraries)}


def cache_path(
    city: City,
    settings: Any,
    seed: int,
    cache_dir: str | Path | None,
    suffix: str,
    versions: dict[str, Any],
) -> Path | None:
    """The cache file of (city, dataclass `settings`, seed, `versions`) in `cache_dir` (None: no
    cache)."""
    if not cache_dir:
        return None
    blob = json.dumps([city_fingerprint(city), asdict(settings), seed, versions], sort_keys=True)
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
    """The metadata of the trained `model` (city, `fields`, seed, training time, settings, the
    versions it was trained with and its own `meta`), beside its file `path` with suffix .json."""
    meta = {
        "method": method,
        "city": model.city,
        **fields,
        "seed": model.seed,
        "train_s": model.train_s,
        "settings": asdict(model.settings),
        "versions": model.versions,
        **model.meta,
    }
    write_text_atomic(path.with_suffix(".json"), json.dumps(meta, indent=2) + "\n")


def read_meta(path: Path, what: str) -> dict[str, Any]:
    """The .json metadata of the model file `path`; DataError naming `what` if either is missing."""
    meta_file = path.with_suffix(".json")
    if not path.is_file() or not meta_file.is_file():
        raise DataError(f"{path}: {what} not found")
    meta: dict[str, Any] = read_json(meta_file)
    return meta


def as_city(city: City | str) -> City:
    """`city`, loaded first when it is a name or folder."""
    return load_city(city) if isinstance(city, str) else city


def tail_mean(values: Sequence[float]) -> float:
    """The mean of the last fifth of a training curve (at least one value; 0.0 when empty)."""
    tail = values[-max(1, len(values) // 5) :] if values else [0.0]
    return float(np.mean(tail))


def cached_versions(path: Path) -> dict[str, Any] | None:
    """The `versions` recorded in the metadata of the model file `path` (None: no readable
    model and metadata there)."""
    meta_file = path.with_suffix(".json")
    if not path.is_file() or not meta_file.is_file():
        return None
    try:
        meta = json.loads(meta_file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    versions = meta.get("versions") if isinstance(meta, dict) else None
    return versions if isinstance(versions, dict) else None


def load_or_train_model(
    path: Path | None,
    load: Callable[[Path], M],
    train: Callable[[], M],
    versions: dict[str, Any],
) -> M:
    """The model cached at `path` if its metadata records exactly `versions`, else `train()`'s,
    written to `path` (None: no cache)."""
    if path is not None and cached_versions(path) == versions:
        return load(path)
    model = train()
    if path is not None:
        model.save(path)
    return model


@dataclass(frozen=True)
class CacheEntry:
    """One trained model in the cache: its file, size (model + metadata) and metadata."""

    path: Path
    size: int
    meta: dict[str, Any]


def cache_entries(root: Path) -> list[CacheEntry]:
    """Every trained model under `root` (`CACHE_KINDS` subfolders), sorted by path."""
    out = []
    for sub, suffix in CACHE_KINDS.items():
        for path in sorted((root / sub).glob(f"*{suffix}")):
            meta_file = path.with_suffix(".json")
            try:
                meta = json.loads(meta_file.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                meta = {}
            size = path.stat().st_size + (meta_file.stat().st_size if meta_file.is_file() else 0)
            out.append(CacheEntry(path, size, meta if isinstance(meta, dict) else {}))
    return out


def clear_cache(root: Path) -> tuple[int, int]:
    """Remove every trained model and its metadata under `root` (only the `CACHE_KINDS` files,
    nothing else there); returns (models removed, bytes freed)."""
    entries = cache_entries(root)
    for e in entries:
        e.path.unlink(missing_ok=True)
        e.path.with_suffix(".json").unlink(missing_ok=True)
    return len(entries), sum(e.size for e in entries)
