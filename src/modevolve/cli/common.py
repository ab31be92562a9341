"""What the `modevolve` commands share: output-path checks, atomic output files, the scenario a
command runs on, the LLM preflight and the command line to continue a stopped run.

Only command modules import this (the root app loads them when they run), so it imports what it
needs at the top.
"""

from __future__ import annotations

import json
import os
import shlex
import sys
import tempfile
from pathlib import Path
from typing import Any

from modevolve.atomic import output_target, write_text_atomic
from modevolve.cities import load_city
from modevolve.errors import ModevolveError
from modevolve.llm import LLMError, LLMSettings, check_endpoint
from modevolve.scenarios import Scenario, check_seed, read_scenario_meta, resolve_scenario


def _existing_ancestor(path: Path) -> Path:
    cur = path.absolute()
    while not cur.exists() and cur != cur.parent:
        cur = cur.parent
    return cur


def _probe_writable(folder: Path, option: str, target: Path) -> None:
    """Create and remove a file in `folder`; a ModevolveError naming `target` if that fails."""
    if not folder.is_dir():
        raise ModevolveError(f"{option} {target}: {folder} is a file, not a folder")
    try:
        fd, name = tempfile.mkstemp(prefix=".modevolve-probe-", dir=folder)
    except OSError as e:
        raise ModevolveError(
            f"{option} {target}: cannot write in {folder} ({e.strerror or e})"
        ) from None
    os.close(fd)
    os.unlink(name)


def check_output_file(path: Path | None, option: str) -> None:
    """Fail before any work if `path` cannot be written as a file (a folder, unwritable)."""
    if path is None or str(path) == "-":
        return
    if path.is_dir():
        raise ModevolveError(f"{option} {path}: is a folder; give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise ModevolveError(f"{option} {path}: the file is not writable")
    try:
        out = output_target(path)
    except ModevolveError as e:
        raise ModevolveError(f"{option} {e}") from None
    if not out.direct:  # a device, FIFO or socket is written in place, not next to
        _probe_writable(_existing_ancestor(out.target.parent), option, path)


def check_output_dir(path: Path, option: str) -> None:
    """Fail before any work if `path` cannot be used as a folder to write in."""
    if path.exists() and not path.is_dir():
        raise ModevolveError(f"{option} {path}: is a file, not a folder")
    _probe_writable(_existing_ancestor(path), option, path)


def write_json_file(path: Path, data: Any) -> None:
    """Write `data` as indented JSON, atomically (`modevolve.atomic`)."""
    write_text_atomic(path, json.dumps(data, indent=2, default=str) + "\n")


def resolve_city_scenario(
    city: str | None, scenario: str, *, seed: int = 0, horizon: int | None = None
) -> Scenario:
    """A CLI scenario: an instance folder runs in the city of its `scenario.json` (an explicit
    `--city` that names another city is an error), everything else in `--city` (default nyc)."""
    check_seed(seed, "--seed")
    own = (read_scenario_meta(scenario).city or None) if Path(scenario).is_dir() else None
    if own is not None:
        if city is not None and load_city(city).source != load_city(own).source:
            raise ModevolveError(
                f"instance {scenario} is for city {own!r} (its scenario.json), not {city!r}; "
                f"drop --city or pass --city {own}"
            )
        city = own
    return resolve_scenario(city or "nyc", scenario, seed=seed, horizon=horizon)


def preflight_llm(settings: LLMSettings) -> None:
    """Before any work: the endpoint must answer (as `llm ping` checks it), else one line."""
    if settings.replay_only:
        return
    try:
        check_endpoint(settings)
    except LLMError as e:
        raise ModevolveError(
            f"the LLM endpoint does not answer: {e} (details: modevolve llm ping)"
        ) from None


def rerun_command(extra: str = "--resume") -> str:
    """The command line this process was started with, plus `extra` if it is not there."""
    args = list(sys.argv[1:])
    if extra and extra not in args:
        args.append(extra)
    return shlex.join(["modevolve", *args])
