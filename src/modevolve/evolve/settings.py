"""Settings of the harmony search over prompts, with the paper's defaults (Sec. 3.3, Sec. 4.1)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from modevolve.dispatch.presets import PRESETS, Preset, PresetName
from modevolve.errors import ModevolveError
from modevolve.prompts import COMPOSITIONS, DEFAULT_COMPOSITION
from modevolve.scenarios import MAX_SEED
from modevolve.sim import Semantics
from modevolve.userfiles import plain, read_toml, toml_table, validation_message


class EvolveSettings(BaseModel):
    """Population N, iterations, HMCR, PAR (Alg. "Generate New Individual"), loop and seeds.

    `par_selects`: the paper's text draws lambda ~ Bernoulli(PAR) and uses W2 when lambda = 1
    (so PAR is the probability of W2, the default here); the authors' code does the opposite.
    Set `par_selects="W3"` for the code's behaviour.

    `preset`: `paper` (the paper's method exactly) or `best` (`modevolve.dispatch.presets`:
    level 1 in rounds, the chain-aware component library, and its own population and
    iterations unless they are given).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    # Numbers are strict (a boolean is not an integer, "5" is not a number) and finite.
    population: int = Field(default=5, ge=1, le=1000, strict=True)
    iterations: int = Field(default=10, ge=0, le=10_000, strict=True)
    hmcr: float = Field(default=0.9, ge=0.0, le=1.0, strict=True, allow_inf_nan=False)
    par: float = Field(default=0.5, ge=0.0, le=1.0, strict=True, allow_inf_nan=False)
    par_selects: Literal["W2", "W3"] = "W2"
    temperature: float = Field(default=0.9, ge=0.0, le=2.0, strict=True, allow_inf_nan=False)
    composition: str = Field(default=DEFAULT_COMPOSITION, strict=True)
    loop: Literal["closed", "open"] = "closed"
    query_interval: int = Field(default=300, ge=1, le=86_400, strict=True)
    seed: int = Field(default=0, ge=0, le=MAX_SEED, strict=True)
    semantics: Semantics = "paper"
    interval: int | None = Field(default=None, ge=1, le=86_400, strict=True)
    workers: int = Field(
        default=0,
        ge=0,
        le=1024,
        strict=True,
        description="0: one per CPU core (threads for an LLM)",
    )
    selection: Literal["rank", "tournament"] = "rank"
    preset: PresetName = "paper"

    @model_validator(mode="before")
    @classmethod
    def _preset_budget(cls, data: Any) -> Any:
        """The preset's population and iterations where they are not given."""
        if isinstance(data, dict) and data.get("preset") in PRESETS:
            p = PRESETS[data["preset"]]
            data = {"population": p.population, "iterations": p.iterations, **data}
        return data

    def model_post_init(self, _: Any) -> None:
        if self.composition not in COMPOSITIONS:
            raise ValueError(
                f"composition must be one of {', '.join(COMPOSITIONS)}, got {self.composition!r}"
            )

    @property
    def preset_spec(self) -> Preset:
        """The preset object `preset` names (the one place settings turn the name into it; a
        copy with another `preset` gets its own)."""
        return PRESETS[self.preset]


def load_evolve_settings(path: str | Path | None = None, **overrides: Any) -> EvolveSettings:
    """Settings from an `[evolve]` TOML table (if given) overridden by explicit values (flags;
    None: not given); a bad value is reported as it was given (`--hmcr 2: hmcr must be in
    [0, 1]`)."""
    data: dict[str, Any] = {}
    if path is not None:
        data = toml_table(read_toml(path), "evolve", path)
    sources = {k: f"{path}: [evolve] {k} = {plain(v)}" for k, v in data.items()}
    if path is not None:  # a bad file value is an error even if a flag overrides it: the file
        _validated(data, sources)  # would be silently wrong for the next run
    for k, v in overrides.items():
        if v is not None:
            data[k], sources[k] = v, f"--{k.replace('_', '-')} {plain(v)}"
    return _validated(data, sources)


def _validated(data: dict[str, Any], sources: dict[str, str]) -> EvolveSettings:
    try:
        return EvolveSettings(**data)
    except ValidationError as e:
        raise ModevolveError(validation_message(e, EvolveSettings, sources=sources)) from None
