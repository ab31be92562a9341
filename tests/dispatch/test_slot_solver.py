"""Level 1's slot solver: scipy's compiled `linear_sum_assignment`, loaded without the rest of
`scipy.optimize` (start-up), and the very function the public import gives."""

from __future__ import annotations

import subprocess
import sys

import numpy as np


def test_slot_solver_is_scipys_solver_loaded_alone() -> None:
    code = (
        "import sys\n"
        "from modevolve.dispatch.assignment import slot_solver\n"
        "solve = slot_solver()\n"
        "alone = 'scipy.optimize' not in sys.modules\n"
        "import scipy.optimize\n"
        "print(alone, solve is scipy.optimize.linear_sum_assignment)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True"]


def test_slot_solver_matches_the_public_import() -> None:
    from scipy.optimize import linear_sum_assignment

    from modevolve.dispatch.assignment import slot_solver

    rng = np.random.default_rng(3)
    for shape in [(1, 1), (5, 9), (30, 30), (40, 70)]:
        cost = rng.integers(0, 1000, size=shape).astype(float)
        rows, cols = slot_solver()(cost)
        ref_rows, ref_cols = linear_sum_assignment(cost)
        assert rows.tolist() == ref_rows.tolist() and cols.tolist() == ref_cols.tolist()
