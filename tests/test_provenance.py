"""Every result says what made it: `provenance()` (library versions, commit, SIMD level) is in
`simulate --json`, bench run records and evolution summaries, and naming it imports no torch."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from modevolve.provenance import provenance

SCRIPT = Path(sys.executable).with_name("modevolve")


def test_provenance_names_libraries_commit_and_simd() -> None:
    p = provenance()
    assert p["numpy"] == np.__version__ and p["python"] == sys.version.split()[0]
    assert p["scipy"] and p["highspy"] and "torch" in p and p["package_version"]
    assert p["commit"] is None or len(p["commit"]) == 40
    assert p["simd"]["machine"] and isinstance(p["simd"]["numpy_dispatch"], list)
    assert p["simd"]["numpy_baseline"]  # every NumPy build has a compiled-in baseline


def test_provenance_does_not_import_torch() -> None:
    code = (
        "import sys; from modevolve.provenance import provenance as p; p(); "
        "print('torch' in sys.modules)"
    )
    cp = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert cp.stdout.strip() == "False"


def test_simulate_json_records_the_provenance(tmp_path: Path) -> None:
    out = tmp_path / "s.json"
    cp = subprocess.run(
        [str(SCRIPT), "simulate", "--scenario", "S1", "--json", str(out)],
        capture_output=True,
        text=True,
    )
    assert cp.returncode == 0, cp.stderr
    p = json.loads(out.read_text())["provenance"]
    assert p["numpy"] == np.__version__ and p["highspy"] and "numpy_dispatch" in p["simd"]


def test_bench_records_and_evolution_run_dirs_record_it(tmp_path: Path) -> None:
    from modevolve.evolve import EvolveSettings, LocalExecutor, evolve
    from modevolve.experiments.runner import execute_run
    from modevolve.experiments.suites import RunSpec
    from modevolve.proposers import OfflineProposer
    from modevolve.scenarios import make_scenario

    result = execute_run(RunSpec("default", "nyc", "P12_C6_T600", 1).to_dict(), "unused", {})
    assert result["status"] == "ok" and result["provenance"]["numpy"] == np.__version__
    sc = make_scenario("nyc", 12, 6, 600, seed=1)
    settings = EvolveSettings(population=1, iterations=0, seed=1)
    evolve(sc, OfflineProposer(1), settings, tmp_path / "run", executor=LocalExecutor("serial"))
    for name in ("config.json", "summary.json"):
        p = json.loads((tmp_path / "run" / name).read_text())["provenance"]
        assert p["numpy"] == np.__version__ and p["simd"]["numpy_baseline"], name
