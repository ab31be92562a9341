"""The test run never touches the user's caches or configuration (tests/conftest.py): the trained
baseline cache and HOME are fresh temporary folders, for this process and every `modevolve` it
starts."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from modevolve.baselines.cache import cache_root

from .conftest import HERMETIC_ROOT

SCRIPT = Path(sys.executable).with_name("modevolve")


def test_cache_and_home_are_temporary() -> None:
    assert cache_root() == HERMETIC_ROOT / "cache" / "modevolve"
    assert Path(os.environ["HOME"]) == HERMETIC_ROOT / "home" == Path.home()
    assert not any(k.startswith("MODEVOLVE_") and k != "MODEVOLVE_CACHE" for k in os.environ)


def test_a_modevolve_subprocess_sees_the_temporary_cache() -> None:
    cp = subprocess.run([str(SCRIPT), "cache", "info"], capture_output=True, text=True)
    assert cp.returncode == 0, cp.stderr
    assert f"cache     {HERMETIC_ROOT / 'cache' / 'modevolve'}" in cp.stdout
