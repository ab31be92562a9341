"""Full RL and RL-Seq give bit-identical tables, weights, orders and waits whether NumPy's and
PyTorch's vectorised kernels are enabled or not, and when every float input moves by 1 ulp
(docs/reproducibility.md says why). Each variant trains and dispatches in its own process
(`float_probe.py`), as on another machine."""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from numpy._core import _multiarray_umath as umath

from tests.extras import available

PROBE = Path(__file__).with_name("float_probe.py")
#: Every SIMD target NumPy dispatches to on this CPU (X86_V3 on an AVX2 machine, more with
#: AVX-512; ASIMD targets on ARM): disabling them all runs NumPy's baseline kernels only.
ENABLED = " ".join(f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f))
VARIANTS = {
    "numpy-baseline-kernels": {"NPY_DISABLE_CPU_FEATURES": ENABLED},
    "torch-default-kernels": {"ATEN_CPU_CAPABILITY": "default"},
}


@functools.cache
def probe(variant: str, perturb: bool = False) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NPY_DISABLE_CPU_FEATURES",)}
    env.pop("ATEN_CPU_CAPABILITY", None)
    env.update(VARIANTS.get(variant, {}))
    args = [sys.executable, str(PROBE), *(["--perturb"] if perturb else [])]
    cp = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert cp.returncode == 0, cp.stderr[-3000:]
    return json.loads(cp.stdout)


def _simd_in(variant: str) -> dict:
    code = "import json; from modevolve.provenance import simd_level as s; print(json.dumps(s()))"
    if variant == "torch-default-kernels":
        code = "import torch; " + code
    env = {**os.environ, **VARIANTS[variant]}
    cp = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    return json.loads(cp.stdout)


def test_the_variants_really_disable_the_vectorised_kernels() -> None:
    """Else the comparisons below prove nothing."""
    if ENABLED:
        assert _simd_in("numpy-baseline-kernels")["numpy_dispatch"] == []
    if available("torch"):
        assert _simd_in("torch-default-kernels")["torch_capability"] == "DEFAULT"


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_vectorised_kernels_do_not_change_training_or_dispatch(variant: str) -> None:
    plain = probe("plain")
    assert plain["full-rl"]["total_wait_s"] > 0
    assert probe(variant) == plain


@pytest.mark.slow
def test_a_one_ulp_perturbation_changes_nothing() -> None:
    """gamma, alpha, the wait scale and RL-Seq's learning rate 1 ulp up while training, then the
    trained values / weights 1 ulp up while dispatching: the same tables, orders and waits."""
    assert probe("plain", perturb=True) == probe("plain")
