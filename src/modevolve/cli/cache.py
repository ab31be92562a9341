"""`modevolve cache ...`: show and clear the cache of trained RL baselines (Full RL, RL-Seq)."""

from __future__ import annotations

from typing import Annotated

import typer

from modevolve.baselines.cache import cache_entries, cache_root, clear_cache
from modevolve.cli.errors import GuardedGroup
from modevolve.provenance import library_versions

cache_app = typer.Typer(
    cls=GuardedGroup,
    help="The trained-baseline cache ($MODEVOLVE_CACHE): show it, clear it.",
    no_args_is_help=True,
)


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n / 2**10:.1f} KiB"


def _versions(v: dict[str, object]) -> str:
    return " ".join(f"{k}={v[k]}" for k in v) if v else "(no versions: retrained on use)"


@cache_app.command("info")
def info() -> None:
    """The cache's path and each trained model: method, city, seed, size and the training and
    library versions it was made with (an entry of other versions is retrained, never used)."""
    root = cache_root()
    entries = cache_entries(root)
    typer.echo(f"cache     {root}")
    typer.echo(f"entries   {len(entries)} ({_size(sum(e.size for e in entries))})")
    typer.echo(f"here      {_versions(dict(library_versions()))}")
    for e in entries:
        m = e.meta
        typer.echo(
            f"{e.path.relative_to(root)}  {m.get('method', '?')} {m.get('city', '?')} "
            f"seed {m.get('seed', '?')}  {_size(e.size)}  {_versions(m.get('versions') or {})}"
        )


@cache_app.command("clear")
def clear(
    yes: Annotated[bool, typer.Option("--yes", "-y", help="Do not ask for confirmation.")] = False,
) -> None:
    """Remove every trained model (and its metadata) from the cache; nothing else there."""
    root = cache_root()
    entries = cache_entries(root)
    if not entries:
        typer.echo(f"cache {root}: nothing to clear")
        return
    if not yes and not typer.confirm(f"remove {len(entries)} trained models from {root}?"):
        raise typer.Exit(1)
    n, size = clear_cache(root)
    typer.echo(f"removed {n} trained models ({_size(size)}) from {root}")
