"""Honest labels in the rendered reports: the clairvoyant reference is not called a bound and is
never ranked, the lower bound is the bound, the proposer is in every CSV and figure title, colour
scales cannot turn 0.01-min noise into a gradient and identical curves are not overprinted."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

from modevolve.baselines.clairvoyant import wait_lower_bound
from modevolve.evolve.executor import LocalExecutor
from modevolve.experiments import figures as fg
from modevolve.experiments.publish import readme_table
from modevolve.experiments.relabel import main_table, relabel_results
from modevolve.experiments.report import report_dir
from modevolve.experiments.report_tables import LOWER_BOUND, LOWER_BOUND_LABEL
from modevolve.experiments.republish import republish_suites
from modevolve.experiments.runner import run_suite
from modevolve.experiments.suites import SUITES, RunSpec, Suite
from modevolve.registry import method_info
from modevolve.scenarios import resolve_scenario

from ._tiny import KINDS

RESULTS = Path(__file__).resolve().parents[2] / "results"
CLAIRVOYANT = "Clairvoyant reference (local search with every request known; not a bound)"


def _refs(quick: bool, proposer: str) -> list[RunSpec]:
    return [RunSpec(m, "nyc", "P12_C6_T600", 1) for m in ("default", "greedy", "clairvoyant")]


REFS = Suite("refs", 1, "table", "Refs table", "Methods and the references.", "same", _refs)


@pytest.fixture(scope="module")
def labelled(tiny_bench: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("labels")
    shutil.copytree(tiny_bench, out, dirs_exist_ok=True)
    for suite in (*KINDS, REFS):
        run_suite(suite, out, LocalExecutor("serial"), progress=False)
    return out


@pytest.fixture(scope="module")
def titles(labelled: Path) -> dict[str, str]:
    """Every figure of the report and its title (captured as it is saved)."""
    seen: dict[str, str] = {}
    real = fg.save_figure

    def keep(fig: Figure, path: Any) -> Any:
        seen[Path(path).name] = fig.get_suptitle()
        return real(fig, path)

    mp = pytest.MonkeyPatch()
    mp.setattr(fg, "save_figure", keep)
    try:
        report_dir(labelled)
    finally:
        mp.undo()
    return seen


def test_the_clairvoyant_is_a_reference_and_the_lower_bound_the_bound(
    labelled: Path, titles: dict[str, str]
) -> None:
    assert method_info("clairvoyant").label == CLAIRVOYANT
    text = (labelled / "report.md").read_text()
    section = text.split("## Refs table")[1].split("\n## ")[0]
    row = next(ln for ln in section.splitlines() if ln.startswith("| ") and CLAIRVOYANT in ln)
    assert "**" not in row  # a reference is never "best"
    bound = next(ln for ln in section.splitlines() if LOWER_BOUND_LABEL in ln)
    want = wait_lower_bound(resolve_scenario("nyc", "P12_C6_T600", seed=1))
    assert f"{want:.2f}" in bound and "**" not in bound
    assert "not a bound" in section and "the proven bound" in section
    with (labelled / "tables" / "refs_main.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    lb = [r for r in rows if r["method"] == LOWER_BOUND]
    assert len(lb) == 1 and float(lb[0]["mean_wait_min"]) == want
    waits = {r["method"]: float(r["mean_wait_min"]) for r in rows}
    assert all(w >= want for w in waits.values())
    md = "\n".join(readme_table(labelled / "tables" / "refs_main.csv", ("greedy", LOWER_BOUND)))
    assert LOWER_BOUND_LABEL in md and md.count("**") == 2  # greedy's cell only


def test_every_csv_and_figure_title_names_the_proposer(
    labelled: Path, titles: dict[str, str]
) -> None:
    tables = sorted((labelled / "tables").glob("*.csv"))
    assert len(tables) >= 10
    for path in tables:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert rows and all(r["proposer"] == "offline" for r in rows), path.name
    assert len(titles) >= 8
    for name, title in titles.items():
        assert "(offline proposer)" in title, (name, title)


def test_a_colour_scale_spans_at_least_half_a_minute() -> None:
    noise = np.array([[7.51, 7.52], [7.50, 7.53]])
    lo, hi = fg.colour_limits(noise)
    assert hi - lo == pytest.approx(fg.MIN_COLOUR_SPAN) and lo < 7.50 and hi > 7.53
    wide = np.array([[5.0, 6.0], [np.nan, 7.0]])
    assert fg.colour_limits(wide) == (5.0, 7.0)


def test_rendered_grid_and_landscape_use_the_minimum_span(tmp_path: Path) -> None:
    grid = np.array([[7.51, 7.52], [7.50, 7.53]])
    limits: list[tuple[float, float]] = []
    real = fg.save_figure

    def keep(fig: Figure, path: Any) -> Any:
        for ax in fig.axes:
            for im in (*ax.images, *ax.collections):
                lo, hi = im.get_clim()
                if lo is not None and hi is not None:
                    limits.append((float(lo), float(hi)))
        return real(fig, path)

    mp = pytest.MonkeyPatch()
    mp.setattr(fg, "save_figure", keep)
    try:
        fg.plot_grid([("best", grid)], [0.8, 0.9], [0.3, 0.5], tmp_path / "g.png", "grid")
        fg.plot_landscape([("S", [0, 1], [0.1, 0.5], grid)], tmp_path / "l.png", "land")
    finally:
        mp.undo()
    assert limits and all(hi - lo >= fg.MIN_COLOUR_SPAN - 1e-9 for lo, hi in limits)


def test_identical_curves_are_merged_and_distinct_ones_styled(tmp_path: Path) -> None:
    same = [0.0, 1.0, 2.0], [3.0, 2.5, 2.5]
    lines = [("a", *same), ("b", *same), ("c", [0.0, 1.0, 2.0], [3.0, 2.6, 2.4])]
    merged = fg.merge_identical(lines)
    assert [m[0] for m in merged] == ["a\n= b\n(identical curves)", "c"]
    styles: list[tuple[str, str]] = []
    real = fg.save_figure

    def keep(fig: Figure, path: Any) -> Any:
        for ax in fig.axes:
            styles.extend((ln.get_linestyle(), str(ln.get_marker())) for ln in ax.get_lines())
            legend = ax.get_legend()
            if legend is not None:
                assert "a\n= b\n(identical curves)" in [t.get_text() for t in legend.get_texts()]
        return real(fig, path)

    mp = pytest.MonkeyPatch()
    mp.setattr(fg, "save_figure", keep)
    try:
        fg.plot_curves([("panel", lines)], tmp_path / "c.png", "curves")
    finally:
        mp.undo()
    assert len(styles) == 2 and styles[0] != styles[1]


def _md_tables(text: str, csv_name: str) -> list[str]:
    """The table after the caption naming `csv_name`."""
    lines = text.split("\n")
    at = next(i for i, ln in enumerate(lines) if f"`tables/{csv_name}`" in ln)
    rest = lines[at + 1 :]
    start = next(i for i, ln in enumerate(rest) if ln.startswith("|"))
    end = next((i for i, ln in enumerate(rest[start:], start) if not ln.startswith("|")), None)
    return rest[start:end]


def test_relabel_redraws_a_method_table_as_the_renderer_does(
    labelled: Path, titles: dict[str, str]
) -> None:
    text = (labelled / "report.md").read_text()
    for name in ("refs_main.csv", "tiny_main.csv"):
        csv_text = (labelled / "tables" / name).read_text()
        assert main_table(csv_text) == _md_tables(text, name), name


def test_relabel_rewrites_the_committed_results_without_runs(tmp_path: Path) -> None:
    out = tmp_path / "results"
    shutil.copytree(RESULTS, out)
    relabel_results(out, command="modevolve results --relabel")
    once = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.suffix != ".json"}
    for path in (out / "tables").glob("*.csv"):
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert all(r["proposer"] == "offline" for r in rows), path.name
        assert not any(r.get("label") == "Clairvoyant reference" for r in rows)
    with (out / "tables" / "table1_main.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    by = {(r["method"], r["scenario"]): float(r["mean_wait_min"]) for r in rows}
    for sc in [f"S{k}" for k in range(1, 10)]:
        bound = by[LOWER_BOUND, sc]
        assert bound == wait_lower_bound(resolve_scenario("nyc", sc))
        assert all(v >= bound - 1e-12 for (m, s), v in by.items() if s == sc)
    report = (out / "report.md").read_text()
    clair = [ln for ln in report.splitlines() if ln.startswith("| Beyond") and CLAIRVOYANT in ln]
    assert len(clair) == 2 and not any("**" in ln for ln in clair)
    assert report.count(LOWER_BOUND_LABEL) == 2 and "offline proposer. The clairvoyant" in report
    assert "| Clairvoyant reference |" not in report
    assert LOWER_BOUND_LABEL in (out / "README-tables.md").read_text()
    assert "Re-rendered since (no run)" in (out / "COMMANDS.md").read_text()
    # the numbers of the runs are the committed ones
    old = {
        (r["method"], r["scenario"]): r["mean_wait_min"]
        for r in csv.DictReader((RESULTS / "tables" / "table2_main.csv").open(newline=""))
        if r["method"] != LOWER_BOUND
    }
    new = csv.DictReader((out / "tables" / "table2_main.csv").open(newline=""))
    assert {
        (r["method"], r["scenario"]): r["mean_wait_min"] for r in new if r["method"] != LOWER_BOUND
    } == old
    relabel_results(out, command="again")
    twice = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.suffix != ".json"}
    assert {k: v for k, v in twice.items() if k != "COMMANDS.md"} == {
        k: v for k, v in once.items() if k != "COMMANDS.md"
    }


def test_whole_suites_replace_their_sections_tables_and_figures(
    labelled: Path, titles: dict[str, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    grid = next(k for k in KINDS if k.kind == "grid")
    monkeypatch.setitem(SUITES, grid.name, grid)
    out = tmp_path / "results"
    (out / "tables").mkdir(parents=True)
    (out / "figures").mkdir()
    (out / "tables" / f"{grid.name}_stale.csv").write_text("old\n")
    (out / "tables" / "other_main.csv").write_text("kept\n")
    shutil.copy(RESULTS / "meta.json", out / "meta.json")
    old = f"# r\n\n## Other\n\nkept\n\n## {grid.title}\n\nstale text\n\n## Last\n\nkept too\n"
    (out / "report.md").write_text(old)
    republish_suites(labelled, out, [grid.name], command="modevolve results --whole-suites")
    text = (out / "report.md").read_text()
    assert "stale text" not in text and "HMCR \\ PAR" in text
    assert text.startswith("# r\n\n## Other\n\nkept\n\n## ") and text.endswith(
        "## Last\n\nkept too\n"
    )
    tables = {p.name for p in (out / "tables").iterdir()}
    assert f"{grid.name}_grid.csv" in tables and f"{grid.name}_stale.csv" not in tables
    assert "other_main.csv" in tables
    assert (out / "figures" / f"{grid.name}_grid.png").stat().st_size > 1000
    commands = (out / "COMMANDS.md").read_text()
    assert f"every run of {grid.name}" in commands and "figures were replaced" in commands
