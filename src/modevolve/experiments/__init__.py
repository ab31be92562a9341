"""Experiments: suites of runs (the paper's tables, ablations, studies beyond the paper), a
resumable runner over local processes or Ray, and reports (tables, heat maps, curves)."""

from modevolve.experiments.report import load_bench, report_any, report_dir
from modevolve.experiments.runner import (
    RunOptions,
    SuiteOutcome,
    execute_run,
    load_result,
    run_suite,
)
from modevolve.experiments.suites import (
    PAPER_SEARCH,
    QUICK_SEARCH,
    SUITES,
    RunSpec,
    SearchBudget,
    Suite,
    get_suite,
)

__all__ = [
    "PAPER_SEARCH",
    "QUICK_SEARCH",
    "SUITES",
    "RunOptions",
    "RunSpec",
    "SearchBudget",
    "Suite",
    "SuiteOutcome",
    "execute_run",
    "get_suite",
    "load_bench",
    "load_result",
    "report_any",
    "report_dir",
    "run_suite",
]
