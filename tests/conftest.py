"""Shared fixtures: the shipped cities and a tiny hand-made city for hand-computed cases.

The whole test run is hermetic: at import, before any test, the trained-baseline cache
(`MODEVOLVE_CACHE`), `HOME` and the XDG and matplotlib folders point into one fresh temporary
folder, and the user's `MODEVOLVE_*` settings are dropped, so no test (nor any `modevolve` it
runs in a subprocess, which inherits the environment) reads or writes the user's caches or
configuration: a warm `~/.cache/modevolve` cannot make a red run green.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from modevolve.cities import City, load_city


def _hermetic_environment() -> Path:
    """Point every per-user folder at a fresh temporary one (removed at exit); return it."""
    root = Path(tempfile.mkdtemp(prefix="modevolve-tests-"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    for name in [k for k in os.environ if k.startswith("MODEVOLVE_")]:
        del os.environ[name]
    folders = {
        "MODEVOLVE_CACHE": "cache/modevolve",
        "HOME": "home",
        "XDG_CACHE_HOME": "cache",
        "XDG_CONFIG_HOME": "config",
        "MPLCONFIGDIR": "matplotlib",
    }
    for var, sub in folders.items():
        (root / sub).mkdir(parents=True, exist_ok=True)
        os.environ[var] = str(root / sub)
    return root


HERMETIC_ROOT = _hermetic_environment()

# Property tests: no per-example deadline (CI machines are shared and slow) and derandomised, so a
# run is reproducible and a red CI is a real failure, not an unlucky draw.
settings.register_profile(
    "modevolve",
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.load_profile("modevolve")


@pytest.fixture(scope="session")
def nyc() -> City:
    return load_city("nyc")


@pytest.fixture(scope="session")
def chicago() -> City:
    return load_city("chicago")


def tiny_city() -> City:
    """Three zones 1, 2, 3 with asymmetric integer travel times (seconds)."""
    tt = np.array([[0, 100, 200], [100, 0, 160], [200, 150, 0]], dtype=float)
    od = np.full((3, 3), 1.0) - np.eye(3)
    return City("tiny", (1, 2, 3), ("A", "B", "C"), tt, od, source="test")


@pytest.fixture(scope="session")
def tiny() -> City:
    return tiny_city()
