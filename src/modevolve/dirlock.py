"""One writer per directory: a run or bench directory is locked while a process writes it.

The lock is `fcntl.flock` on `.lock` in the directory, which holds the holder's pid. The kernel
releases it when the holder exits however it exits (a killed run resumes at once); a second
writer gets a `DirLockedError` naming the holder. Processes forked while the lock is held (pool
workers) drop their inherited copy, so that only the holder keeps the directory locked.
"""

from __future__ import annotations

import fcntl
import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from modevolve.errors import ModevolveError

log = logging.getLogger(__name__)

LOCK_NAME = ".lock"

#: Descriptors of the locks this process holds (closed in a forked child).
_held: set[int] = set()


class DirLockedError(ModevolveError):
    """Another process writes the directory."""


def _drop_inherited() -> None:
    for fd in list(_held):
        with suppress(OSError):
            os.close(fd)
    _held.clear()


os.register_at_fork(after_in_child=_drop_inherited)


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
    except OSError:
        text = ""
    return f"pid {text}" if text.isdigit() else "pid unknown"


@contextmanager
def locked(folder: str | Path, what: str = "directory") -> Iterator[None]:
    """Hold `folder`'s lock for the block (the folder is created); `DirLockedError` at once if
    another process holds it. A file system without locks is written unlocked (logged)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise DirLockedError(
                f"{folder}: this {what} is in use by another modevolve process ({holder}); "
                "wait for it to finish or stop it, then run again"
            ) from None
        except OSError as e:
            os.close(fd)
            log.warning("cannot lock %s (%s); writing it unlocked", folder, e.strerror or e)
            fd = -1
            break
        try:
            st, own = os.stat(path), os.fstat(fd)
            if (st.st_dev, st.st_ino) == (own.st_dev, own.st_ino):
                break
        except FileNotFoundError:
            pass
        os.close(fd)  # the holder removed the file as we opened it: lock the new one
    if fd < 0:
        yield
        return
    _held.add(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        yield
    finally:
        path.unlink(missing_ok=True)  # still holding it, so a waiter sees a fresh file
        _held.discard(fd)
        os.close(fd)


__all__ = ["LOCK_NAME", "DirLockedError", "locked"]
