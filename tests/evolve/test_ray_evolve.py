"""`modevolve evolve --executor ray`: the same best as local processes (needs the `ray` extra),
and a one-line error with how to install it when ray is missing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from tests.extras import available, import_or_skip

SCRIPT = Path(sys.executable).with_name("modevolve")
TINY = ["--proposer", "offline", "--scenario", "P10_C5_T600", "--population", "3"]
TINY += ["--iterations", "1"]

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def _evolve(tmp: Path, name: str, *extra: str) -> tuple[subprocess.CompletedProcess[str], Path]:
    run_dir = tmp / name
    args = [str(SCRIPT), "evolve", *TINY, "--run-dir", str(run_dir), "--json"]
    args += [str(run_dir / "summary_cli.json"), *extra]
    env = {**os.environ, "COLUMNS": "100"}
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=300), run_dir


def _best(run_dir: Path) -> dict[str, Any]:
    s = json.loads((run_dir / "summary_cli.json").read_text())
    code = Path(s["best_objective_file"]).read_text()
    keys = ("best_individual", "best_fitness", "best_mean_wait_min", "evaluations")
    return {**{k: s[k] for k in keys}, "code": code}


@pytest.mark.skipif(available("ray"), reason="ray is installed")
def test_missing_ray_is_exit_2_with_the_install_hint(tmp_path: Path) -> None:
    proc, _ = _evolve(tmp_path, "ray", "--executor", "ray")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'modevolve[ray]'" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_ray_address_needs_the_ray_executor(tmp_path: Path) -> None:
    proc, _ = _evolve(tmp_path, "local", "--ray-address", "127.0.0.1:6379")
    assert proc.returncode == 2 and "--ray-address needs --executor ray" in proc.stderr


@pytest.mark.parametrize("sets", [(), ("--train-seeds", "0-2", "--validate-seeds", "3-4")])
def test_ray_cluster_and_local_processes_give_the_same_best(
    tmp_path: Path, sets: tuple[str, ...]
) -> None:
    # With training instances each (candidate, instance) is a Ray task of its own.
    ray = import_or_skip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        address = ray.get_runtime_context().gcs_address
        ray_args = ("--executor", "ray", "--ray-address", address, *sets)
        on_ray, ray_dir = _evolve(tmp_path, "ray", *ray_args)
    finally:
        ray.shutdown()
    assert on_ray.returncode == 0, on_ray.stderr
    local, local_dir = _evolve(tmp_path, "local", "--workers", "2", *sets)
    assert local.returncode == 0, local.stderr
    assert _best(ray_dir) == _best(local_dir)
