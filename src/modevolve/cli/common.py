"""What every `modevolve` command shares: the error handler, output-path checks, scenario lookup.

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
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import typer
from rich.console import Console
from rich.markup import escape
from typer.core import TyperGroup
from typer.exceptions import TyperException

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


@contextmanager
def handle_errors(user_errors: tuple[type[Exception], ...] = ()) -> Iterator[None]:
    """The one place where an exception becomes a message and an exit status.

    A `ModevolveError`, an OS error on a path or one of `user_errors` is one line on stderr
    (exit 2); Ctrl-C is `stopped: ...` (exit 130; a `KeyboardInterrupt` raised with a message
    says how to continue); anything else is a bug: its traceback and how to report it (exit 70).
    """
    try:
        yield
    except (typer.Exit, typer.Abort, TyperException):  # typer's own exits and usage errors
        raise
    except ModevolveError as e:
        print_error(str(e))
        raise typer.Exit(EXIT_ERROR) from None
    except OSError as e:
        print_error(os_error_message(e))
        raise typer.Exit(EXIT_ERROR) from None
    except user_errors as e:
        print_error(str(e))
        raise typer.Exit(EXIT_ERROR) from None
    except KeyboardInterrupt as e:
        print_error(str(e) or "interrupted", prefix="stopped")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except Exception:  # a bug: show it, and say how to report it
        traceback.print_exc()
        print_error(BUG_REPORT, prefix="internal error")
        raise typer.Exit(EXIT_BUG) from None


class GuardedGroup(TyperGroup):
    """A typer group whose commands run inside `handle_errors` (with its `user_errors`)."""

    user_errors: ClassVar[tuple[type[Exception], ...]] = ()

    def invoke(self, ctx: Any) -> Any:
        with handle_errors(self.user_errors):
            return super().invoke(ctx)


def friendly(fn: F) -> F:
    """`fn` run inside `handle_errors`, for a command mounted on an app that is not guarded."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with handle_errors():
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def fail(message: str, code: int = 1) -> typer.Exit:
    """Print `message` as one error line; the `typer.Exit(code)` to raise (a worthless result)."""
    print_error(message)
    return typer.Exit(code)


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
    """Write `data` as indented JSON (see `write_text_file`)."""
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
    from modevolve.cities import load_city  # keeps start-up light
    from modevolve.scenarios import resolve_scenario  # keeps start-up light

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
    from modevolve.llm import LLMError, check_endpoint  # keeps start-up light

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
