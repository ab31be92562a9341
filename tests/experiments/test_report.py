"""Reports render every suite kind, mark missing methods, and dispatch on the directory."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from modevolve.errors import ModevolveError
from modevolve.evolve.executor import LocalExecutor
from modevolve.experiments.report import report_any, report_dir
from modevolve.experiments.runner import run_suite

from ._tiny import KINDS, TINY, TRAIN


@pytest.fixture(scope="module")
def kinds_bench(tiny_bench: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("kinds")
    shutil.copytree(tiny_bench, out, dirs_exist_ok=True)
    for suite in KINDS:
        run_suite(suite, out, LocalExecutor("serial"), progress=False)
    return out


def test_table_report(tiny_bench: Path, tmp_path: Path) -> None:
    out = tmp_path / "b"
    shutil.copytree(tiny_bench, out)
    text = report_dir(out).read_text()
    assert "## Tiny table" in text
    assert "_missing_" in text and "`no-such-method`: 2 run(s) missing" in text
    assert "Paired difference against the default objective" in text
    assert re.search(r"\| Manual objectives \| Distance \| \d", text)
    assert text.count("**") >= 2  # a best value per column in bold
    for fig in re.findall(r"\]\((figures/[^)]+)\)", text):
        assert (out / fig).stat().st_size > 1000
    names = {p.name for p in (out / "figures").iterdir()}
    assert {"tiny_heatmap.png", "tiny_waits.png", "tiny_fleet.png", "tiny_convergence.png"} <= names
    assert (out / "tables" / "tiny_main.csv").read_text().startswith("city,method,label")


def test_every_kind_renders(kinds_bench: Path) -> None:
    text = report_dir(kinds_bench).read_text()
    for suite in KINDS:
        assert f"## {suite.title}" in text
    assert "Error rate of the answers" in text
    assert "Dynamic closed-loop" in text and "_paper (Table 4)_" in text
    assert "HMCR \\ PAR" in text
    assert "offline proposer does not sample with a temperature" in text
    assert "slots to finish" in text
    assert "held-out size" in text and TRAIN.run_id not in text
    composition = text.split("## Tiny composition")[1].split("\n## ")[0]
    assert "Runs without a result" not in composition and "_missing_" not in composition
    figs = {p.name for p in (kinds_bench / "figures").iterdir()}
    for name in (
        "tiny-grid_grid.png",
        "tiny-temperature_landscape.png",
        "tiny-query_convergence.png",
        "tiny-composition_convergence.png",
        "tiny-temperature_curve.png",
        "tiny-heatmap_P12_C6_T600.png",  # both cities in one figure
    ):
        assert name in figs


def test_report_of_a_partial_bench(tmp_path: Path) -> None:
    """Runs not done yet are reported as such (the manifest is written before any run)."""
    run_suite(TINY, tmp_path, LocalExecutor("serial"), progress=False, only=lambda s: False)
    text = report_dir(tmp_path).read_text()
    assert "_not run_" in text and "0/" in text


def test_report_any_dispatches(tiny_bench: Path, tmp_path: Path) -> None:
    bench = tmp_path / "bench"
    shutil.copytree(tiny_bench, bench)
    assert report_any(bench) == bench / "report.md"
    evo = bench / "evolve" / TRAIN.run_id
    out = report_any(evo)
    assert out == evo / "report.md" and "# Evolution on" in out.read_text()
    with pytest.raises(ModevolveError, match="neither a bench directory"):
        report_any(tmp_path / "nothing")
