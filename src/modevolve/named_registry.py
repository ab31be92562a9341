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
    """Entries by name, in registration order; `what` names them in messages and `error` is what
    `lookup` raises for an unknown name."""

    def __init__(self, what: str, error: type[Exception] = KeyError) -> None:
        self.what = what
        self.error = error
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

    def choices(self) -> Iterable[str]:
        """The names an unknown-name message lists (default: all)."""
        return self._entries

    def lookup(self, name: str) -> T:
        """The entry `name`, or `error` listing the `choices`."""
        try:
            return self._entries[name]
        except KeyError:
            listed = ", ".join(self.choices())
            raise self.error(f"unknown {self.what} {name!r}; choose one of {listed}") from None
