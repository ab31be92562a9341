"""`NamedRegistry`: entries by name, in registration order. The registries of methods
(`modevolve.registry`), searches (`baselines.llm_search`) and proposers (`proposers.factory`)
are each one of these, so that adding one is one `register` line."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from typing import Protocol, TypeVar


class Named(Protocol):
    """What a registry holds: anything with a name."""

    @property
    def name(self) -> str: ...


T = TypeVar("T", bound=Named)


class NamedRegistry(Mapping[str, T]):
    """Entries by name, in registration order; `what` names them in messages."""

    def __init__(self, what: str) -> None:
        self.what = what
        self._entries: dict[str, T] = {}

    def register(self, entry: T, *, replace: bool = False) -> T:
        """Add `entry` (an existing name only with `replace`); returns it."""
        if entry.name in self._entries and not replace:
            raise ValueError(f"{self.what} {entry.name!r} is already registered")
        self._entries[entry.name] = entry
        return entry

    def unregister(self, name: str) -> None:
        self._entries.pop(name, None)

    def __getitem__(self, name: str) -> T:
        return self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def unknown(self, name: str, choices: Iterable[str] | None = None) -> str:
        """The message for a name that is not registered, listing `choices` (default: all)."""
        listed = ", ".join(self._entries if choices is None else choices)
        return f"unknown {self.what} {name!r}; choose one of {listed}"
