"""Access to OpenAI-compatible chat-completion endpoints: settings (`settings`), a retrying client
(`client`), its errors (`errors`) and a cache (`cache`)."""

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
from modevolve.llm.client import LLMClient, LLMReply, LLMUsage, check_endpoint, split_reasoning
from modevolve.llm.errors import (
    LLMAuthError,
    LLMBadRequest,
    LLMBudgetExceeded,
    LLMConnectionError,
    LLMEndpointDown,
    LLMHTTPError,
    LLMInterrupted,
    LLMModelNotFound,
    LLMRateLimited,
    LLMResponseError,
    LLMServerError,
    LLMTimeoutError,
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
    "LLMEndpointDown",
    "LLMError",
    "LLMHTTPError",
    "LLMInterrupted",
    "LLMModelNotFound",
    "LLMRateLimited",
    "LLMReply",
    "LLMResponseError",
    "LLMServerError",
    "LLMSettings",
    "LLMTimeoutError",
    "LLMUsage",
    "canonical_json",
    "check_endpoint",
    "env_name",
    "load_settings",
    "redact",
    "request_key",
    "split_reasoning",
]
