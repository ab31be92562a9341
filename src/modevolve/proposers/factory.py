"""Build a proposer from a name: `offline` (the default without an endpoint), `llm`, `replay`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from modevolve.errors import ModevolveError
from modevolve.llm import LLMCache, LLMClient, load_settings
from modevolve.proposers.base import ObjectiveProposer
from modevolve.proposers.llm import LLMProposer
from modevolve.proposers.offline import OfflineProposer
from modevolve.proposers.replay import RecordedProposer

PROPOSERS = ("offline", "llm", "replay", "auto")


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
    """`auto` is `llm` when an endpoint is configured (flags, env or config), else `offline`.

    The LLM settings are `llm_overrides` (flags) > env > the `[llm]` table of `llm_config` >
    `llm_defaults` and `cache_dir` (the run's reply cache: an explicit `cache_dir` setting from
    any source wins over it) > the settings' defaults (`modevolve.llm.load_settings`)."""
    if kind not in PROPOSERS:
        raise ModevolveError(f"unknown proposer {kind!r}; choose one of {', '.join(PROPOSERS)}")
    if kind == "replay":
        if replay is None:
            raise ModevolveError("--proposer replay needs --replay FILES_OR_FOLDER")
        return RecordedProposer(replay)
    if kind == "offline":
        return OfflineProposer(seed)
    defaults = dict(llm_defaults or {})
    if cache_dir is not None:
        defaults.setdefault("cache_dir", str(cache_dir))
    settings = load_settings(config_file=llm_config, overrides=llm_overrides, defaults=defaults)
    if not settings.configured():
        if kind == "auto":
            return OfflineProposer(seed)
        raise ModevolveError(
            "--proposer llm: no endpoint configured; set MODEVOLVE_LLM_BASE_URL and "
            "MODEVOLVE_LLM_MODEL (or --base-url/--model, or an [llm] table); "
            "see `modevolve llm ping`"
        )
    cache = LLMCache(settings.cache_dir) if settings.cache_dir else None
    return LLMProposer(LLMClient(settings, cache))
