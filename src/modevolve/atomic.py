"""The one writer of output files: nothing the user owns is replaced by something else.

- A regular file (or a new path) is replaced atomically: a temporary file in the same folder,
  flushed and fsynced, then renamed over the target, so a killed process leaves either the old
  file or the new one, never a torn one. A replaced file keeps its permission bits.
- A symbolic link is written through: its target is replaced as above, the link stays a link.
- A device (``/dev/null``, ``/dev/full``, ``/dev/stdout``), a FIFO or a socket is opened and
  written directly, never renamed over; so is a file reached through ``/proc/`` (``/dev/stdout``
  or ``/dev/fd/N`` redirected to a file appends to it).
- A folder given as an output file is an error.

Every failure is an `OutputError` (a `ModevolveError`: one line, exit 2) naming the path, also a
write error on a device (ENOSPC on ``/dev/full``).
"""

from __future__ import annotations

import errno
import json
import os
import re
import stat
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Protocol

from modevolve.errors import ModevolveError

#: Errors a write itself can meet (a full device, a reader that went away, ...).
_WRITE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EPIPE, errno.EROFS}
)

#: How a device, FIFO or socket is opened (a file behind /dev/stdout is appended to).
_DIRECT_FLAGS = os.O_WRONLY | os.O_APPEND | os.O_NOCTTY


class OutputError(ModevolveError):
    """An output file cannot be written (the message names it and why)."""


@dataclass(frozen=True)
class OutputTarget:
    """Where writing `path` lands: `target` (a link resolved), and whether it is written in
    place (`direct`: a device, FIFO, socket or kernel file) or replaced atomically."""

    path: Path
    target: Path
    direct: bool
    exists: bool


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


_OWN_FD = re.compile(r"/proc/(?:self|thread-self|(\d+))/fd/(\d+)|/dev/fd/(\d+)")


def _links(path: Path) -> Iterator[Path]:
    """`path` and each link on the way to its file (at most the kernel's 40)."""
    p = path.absolute()
    for _ in range(40):
        yield p
        if not p.is_symlink():
            return
        p = p.parent / os.readlink(p)


def _through_proc(path: Path) -> bool:
    """`path`, or a link on the way to its file, lies in /proc (`/dev/stdout`, `/dev/fd/1`)."""
    return any(os.path.realpath(p.parent).startswith("/proc/") for p in _links(path))


def _own_fd(path: Path) -> int | None:
    """The descriptor of this process that `path` names (`/dev/stdout`: 1), else None."""
    for p in _links(path):
        m = _OWN_FD.fullmatch(str(p))
        if m and (m.group(1) is None or int(m.group(1)) == os.getpid()):
            return int(m.group(2) or m.group(3))
    return None


def output_target(path: str | Path) -> OutputTarget:
    """What writing `path` does (an `OutputError` for a folder or an unusable link)."""
    path = Path(path)
    try:
        st = os.stat(path)  # follows links
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputError(f"{path}: cannot write ({_reason(e)})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{path}: is a folder; give a file name")
    if st is not None and (not stat.S_ISREG(st.st_mode) or _through_proc(path)):
        return OutputTarget(path, path, True, True)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    return OutputTarget(path, target, False, st is not None)


def _temp_name(target: Path) -> Path:
    return target.with_name(f".{target.name}.{os.getpid()}.{threading.get_ident()}.tmp")


@contextmanager
def atomic_open(
    path: str | Path, *, binary: bool = False, newline: str | None = None
) -> Iterator[IO[Any]]:
    """Open `path` for writing as described above; the file is in place when the block ends
    without an exception (a replaced file is untouched when it raises). Creates parents."""
    out = output_target(path)
    mode = "wb" if binary else "w"
    encoding = None if binary else "utf-8"
    if out.direct:
        for stream in (sys.stdout, sys.stderr):  # what was printed comes first
            with suppress(Exception):
                stream.flush()
        own = _own_fd(out.target)
        try:
            # one of our descriptors (/dev/stdout) is written at its offset, as print does
            fd = os.dup(own) if own is not None else os.open(out.target, _DIRECT_FLAGS)
        except OSError as e:
            raise OutputError(f"{out.path}: cannot write ({_reason(e)})") from None
        try:
            with os.fdopen(fd, mode, encoding=encoding, newline=newline) as fh:
                yield fh
                fh.flush()
        except OSError as e:
            if e.errno not in _WRITE_ERRNOS:
                raise
            raise OutputError(f"{out.path}: cannot write ({_reason(e)})") from None
        return
    target = out.target
    tmp = _temp_name(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        keep_mode = os.stat(target).st_mode & 0o7777 if out.exists else None
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        if keep_mode is not None:
            os.chmod(tmp, keep_mode)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{out.path}: cannot write ({_reason(e)})") from None
    try:
        with os.fdopen(fd, mode, encoding=encoding, newline=newline) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as e:
        if e.errno not in _WRITE_ERRNOS:
            raise
        raise OutputError(f"{out.path}: cannot write ({_reason(e)})") from None
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write `data` to `path` (see the module)."""
    with atomic_open(path, binary=True) as fh:
        fh.write(data)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` (see the module)."""
    with atomic_open(path) as fh:
        fh.write(text)


class _Figure(Protocol):
    def savefig(self, fname: Any, *, format: str) -> None: ...


def save_figure(fig: _Figure, path: str | Path) -> Path:
    """Save a matplotlib figure to `path` (format from its suffix, PNG by default), as above."""
    path = Path(path)
    with atomic_open(path, binary=True) as fh:
        fig.savefig(fh, format=path.suffix.lstrip(".").lower() or "png")
    return path


def write_json_atomic(path: str | Path, data: Any) -> None:
    """Write `data` as JSON (indent 1; what JSON cannot hold is written as its `str`)."""
    write_text_atomic(path, json.dumps(data, indent=1, default=str))


__all__ = [
    "OutputError",
    "OutputTarget",
    "atomic_open",
    "output_target",
    "save_figure",
    "write_bytes_atomic",
    "write_json_atomic",
    "write_text_atomic",
]
