"""Optional extras (PyTorch, Ray, polars): importing one, and saying why it cannot be used.

An extra can be missing, or installed and still not import: a PyTorch wheel cut short (a full
disk, a killed `pip`) leaves `torch/` without its native libraries, and `import torch` raises
`OSError`, not `ImportError`. Both are the same case to a user: the feature needs a package that
does not work. `import_failure` tells them apart in words and `import_optional` turns either into
one `MissingDependencyError` naming the `pip install` to run, so no caller sees a traceback and the
tests of an extra skip rather than error.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from modevolve.errors import MissingDependencyError

__all__ = ["available", "import_failure", "import_optional", "unusable"]


def import_failure(module: str) -> str | None:
    """None when `module` imports; else why not: "not installed", or the exception an installed
    but broken package raised (any exception: a missing native library is an `OSError`)."""
    try:
        importlib.import_module(module)
    except ModuleNotFoundError as e:
        top = module.partition(".")[0]
        if e.name in (module, top):
            return "not installed"
        return f"installed but does not import: {type(e).__name__}: {e}"
    except Exception as e:
        return f"installed but does not import: {type(e).__name__}: {e}"
    return None


def available(module: str) -> bool:
    """Whether `module` imports (an installed but broken package does not count)."""
    return import_failure(module) is None


def unusable(module: str, needs: str, install: str) -> str | None:
    """None when `module` imports; else one line for the user: `needs` (what needs it: "method
    'rl-seq' needs PyTorch"), then `install` (the command that provides it) when it is missing,
    or what went wrong and the reinstall when it is installed but broken."""
    why = import_failure(module)
    if why is None:
        return None
    if why == "not installed":
        return f"{needs}, which is not installed: {install}"
    dist = module.partition(".")[0]
    return f"{needs}, which is {why}; reinstall it: pip install --force-reinstall {dist}"


def import_optional(module: str, needs: str, install: str) -> ModuleType:
    """`module`, or `MissingDependencyError` with `unusable`'s message."""
    message = unusable(module, needs, install)
    if message is not None:
        raise MissingDependencyError(message)
    return importlib.import_module(module)
