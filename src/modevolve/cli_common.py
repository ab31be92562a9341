"""What every `modevolve` command shares: one-line errors, output-path checks, scenario lookup.

Only the standard library, typer and rich are imported here, so that `modevolve --help` starts
fast; the package's heavy modules are imported inside the functions that need them.
"""

from __future__ import annotations

import functools
import json
import os
import shlex
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from modevolve.errors import ModevolveError

if TYPE_CHECKING:
    from modevolve.llm import LLMSettings
    from modevolve.scenarios import Scenario

err = Console(stderr=True, highlight=False, soft_wrap=True)
F = TypeVar("F", bound=Callable[..., Any])

#: Exit status of an error the user can fix (bad input, unusable path, unreachable endpoint).
EXIT_ERROR = 2
#: Exit status of Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130
#: Exit status of a bug (EX_SOFTWARE): an exception that is not a user's error.
EXIT_BUG = 70
BUG_REPORT = (
    "this is a bug in modevolve; please report it to its maintainers with the command line, "
    "`modevolve --verbose ...` output and the traceback above"
)


def one_line(text: str) -> str:
    """`text` with its lines joined, so that an error is always a single line."""
    return " ".join(part.strip() for part in str(text).strip().splitlines() if part.strip())


def print_error(message: str, prefix: str = "error") -> None:
    """Print `message` (user text, escaped) as one line on stderr."""
    err.print(f"[red]{prefix}:[/red] {escape(one_line(message))}")


def os_error_message(e: OSError) -> str:
    """`path: reason` for an OS error on a path (the message names the file)."""
    reason = e.strerror or str(e)
    names = [str(n) for n in (e.filename, e.filename2) if n is not None]
    return f"{' -> '.join(names)}: {reason}" if names else reason


def friendly(fn: F) -> F:
    """Print a `ModevolveError` or an OS error on a path as one line on stderr (exit status 2);
    Ctrl-C says so (exit 130)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except ModevolveError as e:
            print_error(str(e))
            raise typer.Exit(EXIT_ERROR) from None
        except OSError as e:
            print_error(os_error_message(e))
            raise typer.Exit(EXIT_ERROR) from None
        except KeyboardInterrupt:
            print_error("interrupted", prefix="stopped")
            raise typer.Exit(EXIT_INTERRUPTED) from None

    return wrapper  # type: ignore[return-value]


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
    _probe_writable(_existing_ancestor(path.parent), option, path)


def check_output_dir(path: Path, option: str) -> None:
    """Fail before any work if `path` cannot be used as a folder to write in."""
    if path.exists() and not path.is_dir():
        raise ModevolveError(f"{option} {path}: is a file, not a folder")
    _probe_writable(_existing_ancestor(path), option, path)


def write_text_file(path: Path, text: str) -> None:
    """Write `text` to `path` (parents created) through a temporary file: never half-written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_json_file(path: Path, data: Any) -> None:
    write_text_file(path, json.dumps(data, indent=2, default=str) + "\n")


def _instance_city(spec: str) -> str | None:
    meta = Path(spec) / "scenario.json"
    if not meta.is_file():
        return None
    try:
        city = json.loads(meta.read_text(encoding="utf-8")).get("city")
    except (OSError, ValueError, AttributeError):
        return None  # load_instance reports a broken scenario.json with its own message
    return str(city) if city else None


def resolve_city_scenario(
    city: str | None, scenario: str, *, seed: int = 0, horizon: int | None = None
) -> Scenario:
    """A CLI scenario: an instance folder runs in the city of its `scenario.json` (an explicit
    `--city` that names another city is an error), everything else in `--city` (default nyc)."""
    from modevolve.cities import load_city
    from modevolve.scenarios import resolve_scenario

    own = _instance_city(scenario) if Path(scenario).is_dir() else None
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
    from modevolve.llm import LLMError, check_endpoint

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
