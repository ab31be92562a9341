"""Trained-baseline caches with provenance: the key and metadata name the training and library
versions, an entry of other versions is retrained (never used), and `modevolve cache info` /
`modevolve cache clear` show and clear the cache (run as a user would, in subprocesses)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from modevolve.baselines import full_rl
from modevolve.baselines.cache import cache_entries, cache_path, training_versions
from modevolve.baselines.full_rl import FullRLSettings, load_or_train

SCRIPT = Path(sys.executable).with_name("modevolve")
TINY = FullRLSettings(episodes=2, shapes=((12, 5, 600),))


def test_the_key_and_metadata_hold_the_versions(tmp_path: Path, nyc) -> None:
    table = load_or_train(nyc, TINY, 0, tmp_path)
    versions = training_versions(full_rl.TRAINING_VERSION, full_rl.LIBRARIES)
    assert versions["training_version"] == full_rl.TRAINING_VERSION
    assert versions["numpy"] == np.__version__ and versions["python"] and versions["scipy"]
    assert table.versions == versions
    (npz,) = tmp_path.glob("*.npz")
    assert json.loads(npz.with_suffix(".json").read_text())["versions"] == versions
    other = {**versions, "training_version": versions["training_version"] + 1}
    assert cache_path(nyc, TINY, 0, tmp_path, ".npz", versions) == npz
    assert cache_path(nyc, TINY, 0, tmp_path, ".npz", other) != npz


def test_an_entry_of_other_versions_is_retrained_not_used(tmp_path: Path, nyc) -> None:
    first = load_or_train(nyc, TINY, 0, tmp_path)
    (npz,) = tmp_path.glob("*.npz")
    meta_file = npz.with_suffix(".json")
    meta = json.loads(meta_file.read_text())
    meta["versions"]["numpy"] = "0.0.1"  # as if trained by another NumPy
    meta_file.write_text(json.dumps(meta))
    np.savez(npz, values=np.full_like(first.values, -123.0), zone_ids=np.array(nyc.zone_ids))
    again = load_or_train(nyc, TINY, 0, tmp_path)
    assert np.array_equal(again.values, first.values)  # retrained, the stale table unused
    assert json.loads(meta_file.read_text())["versions"] == first.versions  # and replaced
    assert load_or_train(nyc, TINY, 0, tmp_path).train_s == again.train_s  # now a cache hit


def _cli(*args: str, cache: Path, **kw) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MODEVOLVE_CACHE": str(cache)}
    return subprocess.run([str(SCRIPT), *args], env=env, capture_output=True, text=True, **kw)


def test_cache_info_and_clear(tmp_path: Path, nyc) -> None:
    load_or_train(nyc, TINY, 0, tmp_path / "full_rl")
    load_or_train(nyc, TINY, 1, tmp_path / "full_rl")
    (tmp_path / "notes.txt").write_text("not ours")
    info = _cli("cache", "info", cache=tmp_path)
    assert info.returncode == 0, info.stderr
    assert f"cache     {tmp_path}" in info.stdout and "entries   2 (" in info.stdout
    assert "full-rl nyc seed 1" in info.stdout
    assert f"training_version={full_rl.TRAINING_VERSION}" in info.stdout
    assert f"numpy={np.__version__}" in info.stdout

    no = _cli("cache", "clear", cache=tmp_path, input="n\n")
    assert no.returncode == 1 and len(cache_entries(tmp_path)) == 2
    yes = _cli("cache", "clear", "--yes", cache=tmp_path)
    assert yes.returncode == 0 and "removed 2 trained models" in yes.stdout
    assert cache_entries(tmp_path) == [] and list((tmp_path / "full_rl").iterdir()) == []
    assert (tmp_path / "notes.txt").read_text() == "not ours"
    assert "entries   0 (" in _cli("cache", "info", cache=tmp_path).stdout
    assert "nothing to clear" in _cli("cache", "clear", cache=tmp_path).stdout
