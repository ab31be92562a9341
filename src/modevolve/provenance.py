"""What made a number: library versions, the package's commit and the CPU's SIMD level.

`provenance()` is recorded in every summary JSON (`simulate --json`, an evolution's config and
summary), every bench run record and session, and `results/meta.json`. It is cheap: versions come
from the installed distributions' metadata (`importlib.metadata`), so PyTorch is never imported
just to name its version, and the SIMD level is what NumPy (already imported) dispatches to.
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from modevolve import __version__

#: Distributions whose versions are recorded (absent ones as None).
LIBRARIES = ("numpy", "scipy", "highspy", "torch")


def library_version(dist: str) -> str | None:
    """The installed version of distribution `dist` (None when it is not installed)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def library_versions(dists: tuple[str, ...] = LIBRARIES) -> dict[str, str | None]:
    """Python and each of `dists` by name, their installed versions."""
    return {"python": platform.python_version(), **{d: library_version(d) for d in dists}}


def simd_level() -> dict[str, Any]:
    """NumPy's SIMD: the compiled-in baseline and the dispatch targets enabled on this CPU (after
    `NPY_DISABLE_CPU_FEATURES`), and the environment variables that restrict them."""
    umath = importlib.import_module("numpy._core._multiarray_umath")
    features: dict[str, bool] = umath.__cpu_features__
    out: dict[str, Any] = {
        "machine": platform.machine(),
        "numpy_baseline": list(umath.__cpu_baseline__),
        "numpy_dispatch": [f for f in umath.__cpu_dispatch__ if features.get(f)],
    }
    for var in ("NPY_DISABLE_CPU_FEATURES", "ATEN_CPU_CAPABILITY"):
        if os.environ.get(var):
            out[var] = os.environ[var]
    torch = sys.modules.get("torch")  # only when already imported: never load it for this
    if torch is not None:
        out["torch_capability"] = torch.backends.cpu.get_cpu_capability()
    return out


@functools.cache
def source_commit() -> str | None:
    """The git commit of the checkout the package runs from (None outside a git checkout)."""
    here = Path(__file__).resolve().parent
    try:
        cp = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return (cp.stdout.strip() or None) if cp.returncode == 0 else None


def provenance() -> dict[str, Any]:
    """Package version and commit, Python and library versions, platform and SIMD level."""
    return {
        "package_version": __version__,
        "commit": source_commit(),
        **library_versions(),
        "platform": platform.platform(),
        "simd": simd_level(),
    }


__all__ = ["LIBRARIES", "library_version", "library_versions", "provenance", "simd_level"]
