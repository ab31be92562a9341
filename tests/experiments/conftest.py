"""Fixtures of the experiments tests (the tiny suites live in `_tiny`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ._tiny import TINY


@pytest.fixture(scope="session")
def tiny_bench(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny suite run once, serially (shared by the read-only tests)."""
    from modevolve.evolve.executor import LocalExecutor
    from modevolve.experiments.runner import run_suite

    out = tmp_path_factory.mktemp("bench")
    run_suite(TINY, out, LocalExecutor("serial"), progress=False)
    return out
