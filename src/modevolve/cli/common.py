"""What the `modevolve` commands share: output-path checks, atomic output files, the scenario a
command runs on, the LLM preflight, Ctrl-C during LLM calls and the command line to continue a
stopped run.

Only command modules import this (the root app loads them when they run), so it imports what it
needs at the top.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import sys
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from modevolve.atomic import output_target, write_text_atomic
from modevolve.cities import load_city
from modevolve.cli.errors import EXIT_INTERRUPTED, print_error
from modevolve.errors import ModevolveError
from modevolve.instance_sets import instance_scenario
from modevolve.scenarios import Scenario, check_seed, read_scenario_meta, resolve_scenario

if TYPE_CHECKING:
    from modevolve.llm import LLMClient, LLMSettings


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
    city: str | None,
    scenario: str,
    *,
    seed: int = 0,
    horizon: int | None = None,
    scenario_seed: int | None = None,
) -> Scenario:
    """A CLI scenario: an instance folder runs in the city of its `scenario.json` (an explicit
    `--city` that names another city is an error), everything else in `--city` (default nyc).
    `scenario_seed` (`--scenario-seed`) draws the instance of the shape with that seed instead
    (`instance_sets.instance_scenario`); `seed` then does not touch the scenario."""
    check_seed(seed, "--seed")
    if scenario_seed is not None:
        check_seed(scenario_seed, "--scenario-seed")
        return instance_scenario(city or "nyc", scenario, scenario_seed, horizon)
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
    """Before any work: the endpoint must answer a test chat request (`check_endpoint`), else
    one line naming the endpoint and what was wrong."""
    from modevolve.llm import LLMError, check_endpoint  # commands without an LLM never load it
    from modevolve.llm.settings import redact_url

    if settings.replay_only:
        return
    try:
        check_endpoint(settings)
    except LLMError as e:
        raise ModevolveError(
            f"the LLM endpoint {redact_url(settings.effective_base_url)} does not answer: {e} "
            "(details: modevolve llm ping)"
        ) from None


@contextmanager
def interruptible(client: LLMClient | None) -> Iterator[None]:
    """Ctrl-C while `client` works in threads: the first stops it at once (retry waits end, no
    new request is sent; `LLMClient.stop`) and then interrupts as usual, so the command stops
    with its resume line once the requests in flight are answered; a second exits at once
    (130), with the same line. Without a client (or off the main thread) nothing changes."""
    if client is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    presses = 0

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        nonlocal presses
        presses += 1
        client.stop()
        if presses > 1:
            print_error(
                f"interrupted twice: quit without waiting; continue with: {rerun_command()}",
                prefix="stopped",
            )
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(EXIT_INTERRUPTED)
        if client.in_flight:
            print_error(
                f"waiting for {client.in_flight} LLM request(s) in flight (at most "
                f"timeout_s={client.settings.timeout_s:g} s); Ctrl-C again to quit at once",
                prefix="stopping",
            )
        if callable(previous):
            previous(signum, frame)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def rerun_command(extra: str = "--resume") -> str:
    """The command line this process was started with, plus `extra` if it is not there."""
    args = list(sys.argv[1:])
    if extra and extra not in args:
        args.append(extra)
    return shlex.join(["modevolve", *args])
