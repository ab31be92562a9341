"""The optional extras in tests: skip when one is missing or installed but broken.

`pytest.importorskip` skips only on `ImportError`; a PyTorch wheel cut short raises `OSError` at
import (a native library missing), which would error every RL-Seq test instead of skipping it.
"""

from __future__ import annotations

import importlib
from types import ModuleType

import pytest

from modevolve.optional import available, import_failure

__all__ = ["available", "import_or_skip"]


def import_or_skip(module: str) -> ModuleType:
    """`module`, or skip the test, saying why it cannot be used."""
    why = import_failure(module)
    if why is not None:
        pytest.skip(f"{module}: {why}")
    return importlib.import_module(module)
