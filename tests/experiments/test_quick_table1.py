"""The real `table1 --quick` suite: killed after k runs and resumed equals uninterrupted."""

from __future__ import annotations

from pathlib import Path

import pytest

from modevolve.evolve.executor import LocalExecutor
from modevolve.experiments.report import report_dir
from modevolve.experiments.runner import run_suite

from ._tiny import metrics_by_run


class Killed(Exception):
    pass


@pytest.mark.slow
def test_table1_quick_resumes_after_kill(tmp_path: Path) -> None:
    full = tmp_path / "full"
    done = run_suite("table1", full, LocalExecutor("serial"), quick=True, progress=False)
    assert len(done.status) == 42 and done.count("error") == 0
    seen = []

    def killer(spec, result):
        seen.append(spec.run_id)
        if len(seen) == 5:
            raise Killed

    part = tmp_path / "part"
    with pytest.raises(Killed):
        run_suite(
            "table1", part, LocalExecutor("serial"), quick=True, progress=False, on_result=killer
        )
    again = run_suite("table1", part, LocalExecutor("process", 2), quick=True, progress=False)
    assert len(again.executed) + len(again.skipped) == 42
    assert metrics_by_run(part) == metrics_by_run(full)
    text = report_dir(part).read_text()
    assert "| Hybrid | Ours (paper) |" in text and "| Hybrid | Ours (best) |" in text
    assert "heatmap.png" in text
