"""The one registry of proposers that can be named (`--proposer NAME`, a suite's runs):
`offline` (the default without an endpoint), `llm`, `replay`, `auto`, and any registered with
`register_proposer`. Each `ProposerKind` builds the proposer of the hybrid's evolution
(`Proposer[ProposalRequest]`) and, where it can answer them, the proposer of FunSearch / EoH
(`Proposer[SearchRequest]`, built by `modevolve.baselines.llm_search.make_search_proposer`)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from modevolve.errors import ModevolveError
from modevolve.llm import LLMCache, LLMClient, load_settings
from modevolve.named_registry import NamedRegistry
from modevolve.proposers.base import ObjectiveProposer, Proposer
from modevolve.proposers.llm import LLMProposer
from modevolve.proposers.offline import OfflineProposer
from modevolve.proposers.replay import RecordedProposer

__all__ = [
    "PROPOSERS",
    "ProposerKind",
    "ProposerOptions",
    "ProposerRegistry",
    "llm_proposer",
    "make_proposer",
    "register_proposer",
]


@dataclass(frozen=True, slots=True)
class ProposerOptions:
    """What a proposer's builder may use: the seed, the recorded answers of `replay`, and the
    LLM settings (`llm_overrides` (flags) > env > the `[llm]` table of `llm_config` >
    `llm_defaults` and `cache_dir` (the run's reply cache: an explicit `cache_dir` setting from
    any source wins over it) > the settings' defaults, `modevolve.llm.load_settings`)."""

    seed: int = 0
    replay: str | Path | None = None
    llm_config: str | Path | None = None
    llm_overrides: Mapping[str, Any] = field(default_factory=dict)
    llm_defaults: Mapping[str, Any] = field(default_factory=dict)
    cache_dir: str | Path | None = None

    def llm_client(self) -> LLMClient | None:
        """The LLM client of these settings, or None when no endpoint is configured."""
        defaults = dict(self.llm_defaults)
        if self.cache_dir is not None:
            defaults.setdefault("cache_dir", str(self.cache_dir))
        settings = load_settings(
            config_file=self.llm_config, overrides=dict(self.llm_overrides), defaults=defaults
        )
        if not settings.configured():
            return None
        cache = LLMCache(settings.cache_dir) if settings.cache_dir else None
        return LLMClient(settings, cache)


ProposerBuilder = Callable[[ProposerOptions], Proposer[Any]]


@dataclass(frozen=True, slots=True)
class ProposerKind:
    """A named proposer. `objective` builds it for the hybrid's evolution; `search` for the
    FunSearch / EoH searches (``"module:function"`` or a callable; None: it cannot answer
    them, `search_hint` says what to do instead)."""

    name: str
    description: str
    objective: ProposerBuilder
    search: str | ProposerBuilder | None = None
    search_hint: str = ""

    def search_builder(self) -> ProposerBuilder | None:
        ref = self.search
        if not isinstance(ref, str):
            return ref
        module, _, attr = ref.partition(":")
        fn: ProposerBuilder = getattr(importlib.import_module(module), attr)
        return fn


class ProposerRegistry(NamedRegistry[ProposerKind]):
    """The named proposers, in registration order."""

    def __init__(self) -> None:
        super().__init__("proposer", ModevolveError)

    def get_kind(self, name: str) -> ProposerKind:
        return self.lookup(name)

    def searching(self) -> tuple[str, ...]:
        """The names that can answer FunSearch / EoH (and so can run every suite)."""
        return tuple(n for n, k in self._entries.items() if k.search is not None)


PROPOSERS = ProposerRegistry()
register_proposer = PROPOSERS.register


def make_proposer(
    kind: str = "auto",
    *,
    seed: int = 0,
    replay: str | Path | None = None,
    llm_config: str | Path | None = None,
    llm_overrides: dict[str, Any] | None = None,
    llm_defaults: dict[str, Any] | None = None,
    cache_dir: str | Path | None = None,
) -> ObjectiveProposer:
    """The registered proposer `kind` for the hybrid's evolution (`ProposerOptions` for the
    rest); `auto` is `llm` when an endpoint is configured (flags, env or config), else
    `offline`."""
    options = ProposerOptions(
        seed, replay, llm_config, llm_overrides or {}, llm_defaults or {}, cache_dir
    )
    proposer: ObjectiveProposer = PROPOSERS.get_kind(kind).objective(options)
    return proposer


def _offline(options: ProposerOptions) -> OfflineProposer:
    return OfflineProposer(options.seed)


def llm_proposer(options: ProposerOptions) -> LLMProposer:
    """The `llm` proposer: an error when no endpoint is configured."""
    client = options.llm_client()
    if client is None:
        raise ModevolveError(
            "--proposer llm: no endpoint configured; set MODEVOLVE_LLM_BASE_URL and "
            "MODEVOLVE_LLM_MODEL (or --base-url/--model, or an [llm] table); "
            "see `modevolve llm ping`"
        )
    return LLMProposer(client)


def _replay(options: ProposerOptions) -> RecordedProposer:
    if options.replay is None:
        raise ModevolveError("--proposer replay needs --replay FILES_OR_FOLDER")
    return RecordedProposer(options.replay)


def _auto(options: ProposerOptions) -> Proposer[Any]:
    client = options.llm_client()
    return OfflineProposer(options.seed) if client is None else LLMProposer(client)


_SEARCH = "modevolve.baselines.llm_search.factory"
register_proposer(
    ProposerKind(
        "offline", "no LLM: a component library", _offline, f"{_SEARCH}:offline_search_proposer"
    )
)
register_proposer(
    ProposerKind(
        "llm", "an OpenAI-compatible endpoint", llm_proposer, f"{_SEARCH}:llm_search_proposer"
    )
)
register_proposer(
    ProposerKind(
        "replay",
        "recorded answers (--replay)",
        _replay,
        search_hint="to replay, point the LLM cache at recorded answers",
    )
)
register_proposer(
    ProposerKind(
        "auto",
        "llm when an endpoint is configured, else offline",
        _auto,
        f"{_SEARCH}:auto_search_proposer",
    )
)
