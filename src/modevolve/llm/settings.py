"""Settings of the LLM endpoint: a frozen, strictly validated model and its layered loader.

Precedence, highest first: explicit overrides (CLI flags) > environment variables
(`MODEVOLVE_LLM_<FIELD>`, e.g. `MODEVOLVE_LLM_BASE_URL`) > the `[llm]` table of a TOML file
(given explicitly or by `MODEVOLVE_LLM_CONFIG`) > a command's own defaults (e.g. the run's reply
cache) > the defaults below. Every value is validated the same way whatever its source, and an
invalid one is reported as it was given (`MODEVOLVE_LLM_TEMPERATURE=5: temperature must be in
[0, 2]`).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit, urlunsplit

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SecretStr,
    ValidationError,
    field_validator,
    model_validator,
)

from modevolve.errors import DataError, ModevolveError
from modevolve.userfiles import read_toml, toml_table, validation_message

logger = logging.getLogger(__name__)

ENV_PREFIX = "MODEVOLVE_LLM_"
CONFIG_ENV = "MODEVOLVE_LLM_CONFIG"
OPENAI_BASE_URL = "https://api.openai.com/v1"


class LLMError(ModevolveError):
    """Base of every error of the LLM layer; `kind` is a short tag callers can record."""

    kind: str = "llm"


class LLMConfigError(LLMError, ValueError):
    """The LLM settings are invalid or incomplete; the message names the setting and its source."""

    kind = "config"


def redact(secret: str | None) -> str:
    """A form of `secret` safe to print: never the whole value."""
    if not secret:
        return "(none)"
    if len(secret) < 12:
        return "****"
    return f"{secret[:3]}…{secret[-4:]}"


def redact_url(url: str) -> str:
    """`url` with any `user:password@` part replaced by `***@`."""
    parts = urlsplit(url)
    if "@" not in parts.netloc:
        return url
    host = parts.netloc.rsplit("@", 1)[1]
    return urlunsplit(parts._replace(netloc=f"***@{host}"))


class LLMSettings(BaseModel):
    """Where and how to call an OpenAI-compatible chat-completions endpoint."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    base_url: str | None = Field(None, description="API root, e.g. http://localhost:8000/v1.")
    api_key: SecretStr | None = Field(None, description="Bearer token; never printed in full.")
    model: str | None = Field(None, description="Model name as the server knows it.")
    temperature: float = Field(0.9, ge=0.0, le=2.0, description="Sampling temperature.")
    max_tokens: int | None = Field(4096, ge=1, description="Completion token cap per call.")
    timeout_s: float = Field(120.0, gt=0.0, le=3600.0, description="Per-request timeout.")
    max_retries: int = Field(4, ge=0, le=20, description="Retries after the first attempt.")
    backoff_initial_s: float = Field(1.0, gt=0.0, le=3600.0, description="First retry delay.")
    backoff_max_s: float = Field(
        30.0, gt=0.0, le=3600.0, description="Cap on any retry delay, Retry-After included."
    )
    backoff_factor: float = Field(2.0, ge=1.0, le=10.0, description="Delay growth per retry.")
    concurrency: int = Field(4, ge=1, le=256, description="Most requests in flight at once.")
    max_consecutive_failures: int = Field(
        3,
        ge=0,
        description="Stop the run after this many calls in a row failed (0: never).",
    )
    budget_calls: int | None = Field(None, ge=0, description="Most paid calls per run.")
    budget_tokens: int | None = Field(None, ge=0, description="Most paid tokens per run.")
    cache_dir: Path | None = Field(None, description="Where replies are stored for replay.")
    replay_only: bool = Field(False, description="Never call the endpoint; replay the cache.")

    @field_validator("base_url", mode="before")
    @classmethod
    def _check_base_url(cls, v: object) -> object:
        if not isinstance(v, str):
            return v
        v = v.strip().rstrip("/")
        if not v:
            return None
        parts = urlsplit(v)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"must be an http(s) URL such as http://localhost:8000/v1, got {v!r}")
        return v

    @field_validator("model", mode="before")
    @classmethod
    def _check_model(cls, v: object) -> object:
        if isinstance(v, str):
            return v.strip() or None
        return v

    @field_validator("api_key", mode="before")
    @classmethod
    def _check_api_key(cls, v: object) -> object:
        if isinstance(v, str):
            return SecretStr(v.strip()) if v.strip() else None
        return v

    @field_validator("cache_dir", mode="before")
    @classmethod
    def _check_cache_dir(cls, v: object) -> object:
        if isinstance(v, str):
            return Path(v).expanduser() if v.strip() else None
        return v

    @model_validator(mode="after")
    def _check_backoff(self) -> LLMSettings:
        if self.backoff_max_s < self.backoff_initial_s:
            raise ValueError(
                f"backoff_max_s ({self.backoff_max_s:g}) must be at least "
                f"backoff_initial_s ({self.backoff_initial_s:g})"
            )
        return self

    def configured(self) -> bool:
        """Whether an endpoint is configured (a base URL or a model); else use the offline path."""
        return self.base_url is not None or self.model is not None

    @property
    def effective_base_url(self) -> str:
        """The base URL to call: the configured one, else OpenAI's when only a model is given."""
        return self.base_url or OPENAI_BASE_URL

    def api_key_value(self) -> str | None:
        """The API key in clear, for the HTTP client only."""
        return self.api_key.get_secret_value() if self.api_key is not None else None

    def describe(self) -> dict[str, str]:
        """The settings as strings safe to print or log (key and URL credentials redacted)."""
        out: dict[str, str] = {}
        for name in type(self).model_fields:
            value = getattr(self, name)
            if name == "api_key":
                out[name] = redact(self.api_key_value())
            elif name == "base_url" and value is not None:
                out[name] = redact_url(value)
            else:
                out[name] = "(unset)" if value is None else str(value)
        return out


FIELDS: tuple[str, ...] = tuple(LLMSettings.model_fields)


def env_name(field: str) -> str:
    """The environment variable that sets `field`."""
    return ENV_PREFIX + field.upper()


def _parse_bool(text: str) -> bool:
    low = text.strip().lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise ValueError("expected one of 1/0, true/false, yes/no, on/off")


_FLOATS = {"temperature", "timeout_s", "backoff_initial_s", "backoff_max_s", "backoff_factor"}
_INTS = {
    "max_tokens",
    "max_retries",
    "concurrency",
    "budget_calls",
    "budget_tokens",
    "max_consecutive_failures",
}


def _parse_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError("must be a number") from None


def _parse_int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError("must be a whole number") from None


def _env_parser(field: str) -> Callable[[str], object]:
    if field in _FLOATS:
        return _parse_float
    if field in _INTS:
        return _parse_int
    if field == "replay_only":
        return _parse_bool
    return str


#: The command-line flag of a setting where it is not `--` + the field with dashes.
_FLAGS = {"timeout_s": "--timeout"}


def flag_name(field: str) -> str:
    """The command-line flag that sets `field` (as the commands spell it)."""
    return _FLAGS.get(field, "--" + field.replace("_", "-"))


def _show(field: str, value: object) -> str:
    if field == "api_key":
        return "(hidden)"
    return repr(value) if isinstance(value, str) else str(value)


def _read_toml(path: Path) -> dict[str, Any]:
    if not path.exists():
        raise LLMConfigError(f"config file {path} does not exist")
    try:
        table = toml_table(read_toml(path), "llm", path)
    except DataError as e:
        raise LLMConfigError(f"cannot read config file {e}") from None
    if not table:
        logger.debug("config file %s has no [llm] table", path)
    return dict(table)


def load_settings(
    *,
    config_file: str | Path | None = None,
    overrides: Mapping[str, object] | None = None,
    env: Mapping[str, str] | None = None,
    defaults: Mapping[str, object] | None = None,
) -> LLMSettings:
    """Settings from overrides > env > TOML `[llm]` table > `defaults` > the model's defaults;
    `None` overrides and defaults are unset.

    `env` defaults to `os.environ`; the TOML file is `config_file`, else `$MODEVOLVE_LLM_CONFIG`.
    `defaults` are a command's own defaults (the run's cache, `llm ping`'s short timeout): any
    source beats them. Raises `LLMConfigError` naming each bad value as it was given.
    """
    env = os.environ if env is None else env
    values: dict[str, object] = {}
    sources: dict[str, str] = {}

    for key, value in (defaults or {}).items():
        if key not in FIELDS:
            raise LLMConfigError(f"unknown LLM setting {key!r}; known: {', '.join(FIELDS)}")
        if value is not None:
            values[key], sources[key] = value, f"{key} = {_show(key, value)} (default)"

    path = config_file if config_file is not None else (env.get(CONFIG_ENV) or None)
    if path is not None:
        path = Path(path).expanduser()
        for key, value in _read_toml(path).items():
            if key not in FIELDS:
                raise LLMConfigError(
                    f"{path}: unknown setting {key!r} in [llm]; known: {', '.join(FIELDS)}"
                )
            values[key], sources[key] = value, f"{path}: [llm] {key} = {_show(key, value)}"

    for field in FIELDS:
        raw = env.get(env_name(field))
        if raw is None or not raw.strip():
            continue
        given = f"{env_name(field)}={'(hidden)' if field == 'api_key' else raw.strip()}"
        try:
            values[field] = _env_parser(field)(raw.strip())
        except ValueError as e:
            raise LLMConfigError(f"{given}: {field}: {e}") from None
        sources[field] = given

    for key, value in (overrides or {}).items():
        if key not in FIELDS:
            raise LLMConfigError(f"unknown LLM setting {key!r}; known: {', '.join(FIELDS)}")
        if value is not None:
            values[key], sources[key] = value, f"{flag_name(key)} {_show(key, value)}"

    try:
        return LLMSettings(**values)  # type: ignore[arg-type]
    except ValidationError as e:
        raise LLMConfigError(_explain(e, sources)) from None


def _explain(error: ValidationError, sources: Mapping[str, str]) -> str:
    shown = {f: f"{f} = (hidden)" for f in ("api_key",) if f not in sources}
    return validation_message(error, LLMSettings, sources={**shown, **sources})
