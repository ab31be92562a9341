"""How every `modevolve` command ends: the one error handler, its exit statuses and messages.

Only the standard library, typer and rich are imported here: the root app imports this module, so
`modevolve --help` stays fast.
"""

from __future__ import annotations

import functools
import os
import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, ClassVar, TypeVar

import typer
from rich.console import Console
from rich.markup import escape
from typer.core import TyperGroup
from typer.exceptions import TyperException

from modevolve.errors import ModevolveError

err = Console(stderr=True, highlight=False, soft_wrap=True)
F = TypeVar("F", bound=Callable[..., Any])

#: Exit status of an error the user can fix (bad input, unusable path, unreachable endpoint).
EXIT_ERROR = 2
#: Exit status of Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130
#: Exit status when the reader of stdout has gone (`modevolve ... | head`): 128 + SIGPIPE, as a
#: shell reports a program that a closed pipe stopped; nothing is printed.
EXIT_BROKEN_PIPE = 141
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


def quiet_stdout() -> int:
    """Point stdout at /dev/null after its reader has gone, so that no later write or the
    interpreter's final flush fails again; returns `EXIT_BROKEN_PIPE`."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # no file descriptor behind stdout: nothing to redirect
        pass
    return EXIT_BROKEN_PIPE


def _on_broken_pipe(self: Console) -> None:
    self.quiet = True
    raise SystemExit(quiet_stdout())


#: rich's own hook for a closed stdout (its default exits 1): the same quiet exit as ours.
Console.on_broken_pipe = _on_broken_pipe  # type: ignore[method-assign]


def flush_stdout() -> None:
    """Flush stdout at exit; a closed pipe there ends the process quietly (`quiet_stdout`)."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        sys.exit(quiet_stdout())


@contextmanager
def handle_errors(user_errors: tuple[type[Exception], ...] = ()) -> Iterator[None]:
    """The one place where an exception becomes a message and an exit status.

    A `ModevolveError`, an OS error on a path or one of `user_errors` is one line on stderr
    (exit 2); a closed stdout (`... | head`) ends quietly (exit 141); Ctrl-C is `stopped: ...`
    (exit 130; a `KeyboardInterrupt` raised with a message says how to continue); anything else
    is a bug: its traceback and how to report it (exit 70).
    """
    try:
        yield
    except (typer.Exit, typer.Abort, TyperException):  # typer's own exits and usage errors
        raise
    except ModevolveError as e:
        print_error(str(e))
        raise typer.Exit(EXIT_ERROR) from None
    except BrokenPipeError:
        raise typer.Exit(quiet_stdout()) from None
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
