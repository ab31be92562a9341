"""A run directory's layout is declared once (`modevolve.runlayout`); `RunDir` extends it."""

from __future__ import annotations

from pathlib import Path

from modevolve.evolve.rundir import RunDir
from modevolve.runlayout import MANIFEST_NAME, RunLayout, run_holding


def test_rundir_is_the_layout(tmp_path: Path) -> None:
    rd, layout = RunDir(tmp_path), RunLayout(tmp_path)
    assert isinstance(rd, RunLayout)
    assert rd.best_steps_dir == layout.best_steps_dir == tmp_path / "best" / "steps"
    assert rd.best_manifest_file == tmp_path / "best" / "steps" / MANIFEST_NAME
    assert rd.individual_file(42) == tmp_path / "individuals" / "ind_00042.json"
    assert RunLayout.config_file == Path("config.json")


def test_run_holding_a_steps_folder(tmp_path: Path) -> None:
    run = RunLayout(tmp_path / "run")
    run.best_steps_dir.mkdir(parents=True)
    assert run_holding(run.best_steps_dir) is None and not run.looks_like_run()
    run.config_file.write_text("{}")
    found = run_holding(run.best_steps_dir)
    assert found is not None and found.root == run.root.resolve() and run.looks_like_run()
    assert run_holding(tmp_path) is None  # a folder above a run is not in it


def test_individual_files_in_order(tmp_path: Path) -> None:
    rd = RunDir(tmp_path)
    assert rd.individual_files() == []
    rd.individuals_dir.mkdir()
    for k in (3, 1, 2):
        rd.individual_file(k).write_text("{}")
    assert [p.name for p in rd.individual_files()] == [f"ind_0000{k}.json" for k in (1, 2, 3)]
