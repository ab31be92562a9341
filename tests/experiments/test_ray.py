"""The Ray executor gives the same results as the local one (needs the `ray` extra)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from modevolve.errors import ModevolveError
from modevolve.experiments.runner import run_suite
from tests.extras import import_or_skip

from ._tiny import TINY, metrics_by_run


def test_missing_ray_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from modevolve.experiments.ray_executor import RayExecutor

    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ModevolveError, match=r"pip install 'modevolve\[ray\]'"):
        RayExecutor()


def test_ray_and_local_executors_agree(tiny_bench: Path, tmp_path: Path) -> None:
    ray = import_or_skip("ray")
    from modevolve.experiments.ray_executor import RayExecutor

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        ex = RayExecutor()
        assert ex.workers == 2
        assert sorted(ex.map_unordered(pow, [(2, 3), (3, 2)])) == [(0, 8), (1, 9)]
        outcome = run_suite(TINY, tmp_path, ex, progress=False)
        ex.close()
        assert ray.is_initialized()  # it did not start this instance, so it leaves it running
    finally:
        ray.shutdown()
    assert outcome.count("missing") == 2 and outcome.count("error") == 0
    assert metrics_by_run(tmp_path) == metrics_by_run(tiny_bench)
