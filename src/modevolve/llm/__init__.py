"""Access to OpenAI-compatible chat-completion endpoints: settings, a retrying client, a cache."""

from __future__ import annotations

from modevolve.llm.cache import (
    CacheEntry,
    CacheStats,
    LLMCache,
    LLMCacheError,
    LLMCacheMiss,
    canonical_json,
    request_key,
)
from modevolve.llm.client import (
    LLMAuthError,
    LLMBadRequest,
    LLMBudgetExceeded,
    LLMClient,
    LLMConnectionError,
    LLMHTTPError,
    LLMModelNotFound,
    LLMRateLimited,
    LLMReply,
    LLMResponseError,
    LLMServerError,
    LLMTimeoutError,
    LLMUsage,
    split_reasoning,
)
from modevolve.llm.settings import (
    LLMConfigError,
    LLMError,
    LLMSettings,
    env_name,
    load_settings,
    redact,
)

__all__ = [
    "CacheEntry",
    "CacheStats",
    "LLMAuthError",
    "LLMBadRequest",
    "LLMBudgetExceeded",
    "LLMCache",
    "LLMCacheError",
    "LLMCacheMiss",
    "LLMClient",
    "LLMConfigError",
    "LLMConnectionError",
    "LLMError",
    "LLMHTTPError",
    "LLMModelNotFound",
    "LLMRateLimited",
    "LLMReply",
    "LLMResponseError",
    "LLMServerError",
    "LLMSettings",
    "LLMTimeoutError",
    "LLMUsage",
    "canonical_json",
    "env_name",
    "load_settings",
    "redact",
    "request_key",
    "split_reasoning",
]
