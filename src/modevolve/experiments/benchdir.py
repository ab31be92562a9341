"""The layout of a bench directory, and reading and writing of its files.

Layout::

    suites/<suite>[-quick].json    the suite's manifest (its runs, with their tags)
    sessions/<suite>[-quick].json  one entry per `run_suite` call: its wall time and workers
    runs/<run_id>.json             one result per run, written atomically (the "done" marker)
    runs/<run_id>.records.csv      per-passenger records of the run
    runs/<run_id>.events.csv       its event log (fleet state over time)
    evolve/<run_id>/               an evolution's run directory (`modevolve.evolve.rundir`)
    report.md                      the report (`modevolve.experiments.report.report_dir`)
    tables/<suite>_<what>.csv      its tables
    figures/<suite>_<what>.png     its figures

A result's `files` and `evolve_dir` are paths relative to the bench directory.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from modevolve.atomic import write_json_atomic, write_text_atomic
from modevolve.dirlock import locked
from modevolve.errors import DataError
from modevolve.evolve.rundir import RunDir, Subpath
from modevolve.experiments import analysis as an
from modevolve.experiments.suites import SUITES, RunSpec
from modevolve.userfiles import read_json

log = logging.getLogger(__name__)

#: A run result's `status`.
STATUSES = ("ok", "missing", "error")

#: The result keys that hold a run's CSV text until it is stored, and each file's suffix.
CSV_FILES = (("records_csv", "records"), ("events_csv", "events"))


@dataclass(frozen=True)
class BenchDir:
    """A bench directory (the folder need not exist yet)."""

    root: Path

    def lock(self) -> AbstractContextManager[None]:
        """Hold the bench directory while running a suite in it (`modevolve.dirlock`)."""
        return locked(self.root, "bench directory")

    def rel(self, path: Path) -> str:
        """`path` relative to the bench directory, with forward slashes."""
        return path.relative_to(self.root).as_posix()

    def evolve_dir(self, run_id: str) -> RunDir:
        """The run directory of an evolution run."""
        return RunDir(self.root / "evolve" / run_id)

    # -- manifests

    suites_dir = Subpath("suites")

    def is_bench(self) -> bool:
        """The directory holds at least one suite manifest."""
        return self.suites_dir.is_dir() and any(self.suites_dir.glob("*.json"))

    def manifest_file(self, manifest_name: str) -> Path:
        """A suite's manifest (`manifest_name`: ``<suite>`` or ``<suite>-quick``)."""
        return self.suites_dir / f"{manifest_name}.json"

    def write_manifest(self, manifest_name: str, manifest: Mapping[str, Any]) -> Path:
        path = self.manifest_file(manifest_name)
        write_json_atomic(path, dict(manifest))
        return path

    def read_manifests(self) -> list[dict[str, Any]]:
        """Every readable manifest, in the suites' order (a quick one after the full one)."""
        order = {name: k for k, name in enumerate(SUITES)}
        manifests = []
        for path in sorted(self.suites_dir.glob("*.json")):
            data = read_json(path)
            runs = data.get("runs")
            if not isinstance(runs, list) or not all(isinstance(r, dict) for r in runs):
                raise DataError(f"{path}: not a suite manifest (its 'runs' must be a list of runs)")
            manifests.append(data)
        manifests.sort(key=lambda m: (order.get(m.get("suite"), 99), bool(m.get("quick"))))
        return manifests

    # -- run results

    runs_dir = Subpath("runs")

    def result_file(self, run_id: str) -> Path:
        """A run's result (its presence means the run is done)."""
        return self.runs_dir / f"{run_id}.json"

    def run_csv(self, run_id: str, suffix: str) -> Path:
        """`runs/<run_id>.<suffix>.csv` (suffix ``records`` or ``events``)."""
        return self.runs_dir / f"{run_id}.{suffix}.csv"

    def read_result(self, run_id: str) -> dict[str, Any] | None:
        """A run's result, or None when absent or unreadable (then it is run again)."""
        path = self.result_file(run_id)
        if not path.is_file():
            return None
        try:
            data = read_json(path)
        except DataError as e:
            log.warning("ignoring an unreadable result (the run is repeated): %s", e)
            return None
        return data if data.get("status") in STATUSES else None

    def read_results(self) -> dict[str, dict[str, Any]]:
        """Every readable result, by run id."""
        results = {}
        for path in sorted(self.runs_dir.glob("*.json")):
            try:
                data = read_json(path)
            except DataError as e:
                log.warning("ignoring an unreadable result: %s", e)
                continue
            if data.get("status") not in STATUSES:
                log.warning(
                    "ignoring %s: not a run result (no status %s)", path, "/".join(STATUSES)
                )
                continue
            results[str(data.get("run_id", path.stem))] = data
        return results

    def write_result(self, result: dict[str, Any]) -> Path:
        """Move the result's CSV texts into their files (its `files`), then write its JSON
        (last: its presence means the run is done)."""
        run_id = result["run_id"]
        files = {}
        for key, suffix in CSV_FILES:
            text = result.pop(key, None)
            if text is not None:
                path = self.run_csv(run_id, suffix)
                write_text_atomic(path, text)
                files[suffix] = str(path.relative_to(self.root))
        result["files"] = files
        path = self.result_file(run_id)
        write_json_atomic(path, result)
        return path

    def read_records(self, result: Mapping[str, Any]) -> an.Records | None:
        """A stored result's per-passenger records, None when it has none."""
        path = self._file(result, "records")
        return an.read_records(path) if path is not None else None

    def read_events(self, result: Mapping[str, Any]) -> list[an.Event] | None:
        """A stored result's event log, None when it has none."""
        path = self._file(result, "events")
        return an.read_events(path) if path is not None else None

    def _file(self, result: Mapping[str, Any], suffix: str) -> Path | None:
        name = result.get("files", {}).get(suffix)
        path = self.root / name if name else None
        return path if path is not None and path.is_file() else None

    # -- sessions

    sessions_dir = Subpath("sessions")

    def session_file(self, manifest_name: str) -> Path:
        """The suite's session log."""
        return self.sessions_dir / f"{manifest_name}.json"

    def read_sessions(self, manifest_name: str) -> list[dict[str, Any]]:
        try:
            data = read_json(self.session_file(manifest_name), expect=list)
        except DataError:
            return []
        return [s for s in data if isinstance(s, dict)]

    def append_session(self, manifest_name: str, session: Mapping[str, Any]) -> None:
        sessions = self.read_sessions(manifest_name)
        sessions.append(dict(session))
        write_json_atomic(self.session_file(manifest_name), sessions)

    # -- the report

    report_md = Subpath("report.md")
    tables_dir = Subpath("tables")
    figures_dir = Subpath("figures")

    def table_file(self, manifest_name: str, what: str) -> Path:
        """A table of the suite's report section."""
        return self.tables_dir / f"{manifest_name}_{what}.csv"

    def figure_file(self, manifest_name: str, what: str) -> Path:
        """A figure of the suite's report section."""
        return self.figures_dir / f"{manifest_name}_{what}.png"


@dataclass
class Bench:
    """A bench directory's manifests and run results, loaded (records read on demand)."""

    root: Path
    manifests: list[dict[str, Any]]
    results: dict[str, dict[str, Any]]
    _records: dict[str, an.Records | None] = field(default_factory=dict)

    @property
    def dir(self) -> BenchDir:
        return BenchDir(self.root)

    def ok(self, spec: RunSpec) -> dict[str, Any] | None:
        """The run's result when it succeeded."""
        r = self.results.get(spec.run_id)
        return r if r is not None and r.get("status") == "ok" else None

    def records(self, spec: RunSpec) -> an.Records | None:
        if spec.run_id not in self._records:
            r = self.ok(spec)
            self._records[spec.run_id] = self.dir.read_records(r) if r is not None else None
        return self._records[spec.run_id]

    def events(self, spec: RunSpec) -> list[an.Event] | None:
        r = self.ok(spec)
        return self.dir.read_events(r) if r is not None else None


def load_bench(root: str | Path) -> Bench:
    """Read a bench directory's manifests and results."""
    d = BenchDir(Path(root))
    return Bench(d.root, d.read_manifests(), d.read_results())


__all__ = ["CSV_FILES", "STATUSES", "Bench", "BenchDir", "load_bench"]
