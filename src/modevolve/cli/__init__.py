"""The `modevolve` command line: argument parsing and printing only; the work is in the library.

`root` holds the app and `main` (the console script `modevolve.cli:main`); one module per command
group (`simulate`, `evolve`, `bench`, `data`, `llm`, `objective`, `prompt`); `common` the error
handler and the path and scenario helpers; `options` the options that several commands share.
"""

from __future__ import annotations

from modevolve.cli.errors import friendly
from modevolve.cli.root import app, main

__all__ = ["app", "friendly", "main"]
