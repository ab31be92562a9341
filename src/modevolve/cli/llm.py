"""`modevolve llm ...`: check the configured endpoint and inspect a reply cache."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from modevolve.cli.errors import GuardedGroup
from modevolve.cli.options import BaseUrlOpt, ConfigOpt, LLMModelOpt, finite
from modevolve.llm.cache import LLMCache
from modevolve.llm.client import PROBE_UPDATE, LLMClient
from modevolve.llm.errors import LLMModelNotFound, LLMResponseError
from modevolve.llm.settings import (
    CONFIG_ENV,
    LLMError,
    LLMSettings,
    env_name,
    load_settings,
    redact,
    redact_url,
)

llm_app = typer.Typer(
    cls=GuardedGroup,
    help="The LLM endpoint: check it, inspect the reply cache.",
    no_args_is_help=True,
)

PING_MAX_TOKENS = 256
#: `llm ping`'s timeout where neither --timeout, the env nor the file sets timeout_s.
PING_TIMEOUT_S = 20.0
PING_MESSAGES = [{"role": "user", "content": "Reply with the single word: pong"}]


def not_configured() -> str:
    """What to do when no endpoint is configured."""

    return f"""No LLM endpoint is configured, so modevolve uses its offline proposer.
To use a model, set the endpoint and model, for example:
  export {env_name("base_url")}=http://localhost:8000/v1   # vLLM; Ollama: :11434/v1
  export {env_name("model")}=Qwen/Qwen2.5-7B-Instruct
  export {env_name("api_key")}=...                          # only if the server needs one
or pass --base-url/--model/--api-key, or put them in an [llm] table of a TOML file
given with --config (or {CONFIG_ENV})."""


def _fail(message: str) -> typer.Exit:
    typer.echo(f"FAILED: {message}", err=True)
    return typer.Exit(1)


@llm_app.command("ping")
def ping(
    base_url: BaseUrlOpt = None,
    api_key: Annotated[str | None, typer.Option("--api-key", help="API key, if needed.")] = None,
    model: LLMModelOpt = None,
    config: ConfigOpt = None,
    timeout: Annotated[
        float | None,
        typer.Option("--timeout", help="Seconds per request (default 20).", callback=finite),
    ] = None,
) -> None:
    """List the endpoint's models and ask for a tiny completion; exit 1 saying what is wrong."""

    try:
        settings = load_settings(
            config_file=config,
            overrides={
                "base_url": base_url,
                "api_key": api_key,
                "model": model,
                "timeout_s": timeout,
                "max_retries": 0,
            },
            defaults={"timeout_s": PING_TIMEOUT_S},
        )
    except LLMError as e:
        raise _fail(str(e)) from None
    if not settings.configured():
        typer.echo(not_configured(), err=True)
        raise typer.Exit(1)
    cap = min(settings.max_tokens or PING_MAX_TOKENS, PING_MAX_TOKENS)
    settings = settings.model_copy(update={**PROBE_UPDATE, "max_tokens": cap})
    typer.echo(f"endpoint  {redact_url(settings.effective_base_url)}")
    typer.echo(f"model     {settings.model or '(not set)'}")
    typer.echo(f"api key   {redact(settings.api_key_value())}")
    with LLMClient(settings) as client:
        served = _check_models(client, settings)
        _check_chat(client, settings, served)
    typer.echo("OK: the endpoint answers chat completions.")


def _check_models(client: LLMClient, settings: LLMSettings) -> list[str] | None:
    """The served model list, or None where the server has no usable /models."""

    try:
        served = client.list_models()
    except (LLMModelNotFound, LLMResponseError) as e:
        typer.echo(f"models    not listed by the server ({e}); trying a completion anyway")
        return None
    except LLMError as e:
        raise _fail(str(e)) from None
    shown = ", ".join(served[:10]) + (f" (+{len(served) - 10} more)" if len(served) > 10 else "")
    typer.echo(f"models    {len(served)} listed: {shown or '(none)'}")
    if settings.model is not None and served and settings.model not in served:
        typer.echo(f"warning   {settings.model!r} is not among the listed models")
    return served


def _check_chat(client: LLMClient, settings: LLMSettings, served: list[str] | None) -> None:

    if settings.model is None and served is not None and len(served) > 1:
        raise _fail(
            f"no model set; choose one with --model or {env_name('model')}: "
            + ", ".join(served[:10])
        )
    try:
        reply = client.complete(PING_MESSAGES, temperature=0.0)
    except LLMResponseError as e:
        if e.finish_reason == "length":
            typer.echo(
                f"chat      answered, but the answer was empty within {settings.max_tokens} "
                f"tokens (a reasoning model?); give runs a larger max_tokens"
            )
            return
        raise _fail(str(e)) from None
    except LLMModelNotFound as e:
        extra = f" Served models: {', '.join(served[:10])}." if served else ""
        raise _fail(str(e) + extra) from None
    except LLMError as e:
        raise _fail(str(e)) from None
    typer.echo(
        f"chat      {reply.model} answered {reply.text[:60]!r} in {reply.latency_s:.2f} s "
        f"({reply.prompt_tokens}+{reply.completion_tokens} tokens)"
    )


@llm_app.command("cache-stats")
def cache_stats(
    directory: Annotated[Path, typer.Argument(help="The cache folder (cache_dir).")],
) -> None:
    """Count the replies in a cache folder: entries, corrupt files, tokens, models."""

    if not directory.is_dir():
        raise _fail(f"{directory} is not a folder")
    try:
        st = LLMCache(directory).stats()
    except LLMError as e:
        raise _fail(str(e)) from None
    typer.echo(f"cache        {st.directory}")
    typer.echo(f"entries      {st.entries}")
    typer.echo(f"corrupt      {st.corrupt}")
    typer.echo(f"tmp files    {st.tmp_files} (left by interrupted writes; safe to delete)")
    typer.echo(f"size         {st.bytes / 1024:.1f} KiB")
    typer.echo(f"tokens       {st.prompt_tokens} prompt + {st.completion_tokens} completion")
    for name, n in sorted(st.models.items(), key=lambda kv: (-kv[1], kv[0])):
        typer.echo(f"model        {name}: {n}")
    if st.oldest is not None:
        typer.echo(f"written      {st.oldest} .. {st.newest}")
