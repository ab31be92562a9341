"""Atomic file writes: a killed process leaves either the old file or the new one, never a torn
one (temporary file in the same folder, flushed and fsynced, then renamed over the target)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def write_text_atomic(path: Path, text: str) -> None:
    """Write `text` (UTF-8) to `path`, creating its parents."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_json_atomic(path: Path, data: Any) -> None:
    """Write `data` as JSON (indent 1; what JSON cannot hold is written as its `str`)."""
    write_text_atomic(path, json.dumps(data, indent=1, default=str))


__all__ = ["write_json_atomic", "write_text_atomic"]
