"""The method's presets: `paper` (the paper's method exactly) and `best` (what we found best).

`best` changes three things, each within the paper's idea (an objective designed by the
proposer, every constraint enforced by an exact solver, level 2 exact):

- level 1 in rounds (`modevolve.dispatch.rounds`): the step's objective is re-solved exactly on
  updated taxi states until every passenger is committed, so a taxi's second and third
  passengers of a batch are priced from where and when it really is (the paper's batch level 1
  prices them from the taxi's state before the batch, with only a load term standing in);
- the offline proposer's `best` component library adds the terms that use those states (the
  reach time and the drop-off time, `proposers.components.EXTENDED`);
- a larger search budget (population and iterations), affordable because level 1 is solved
  by the algebraic routes in milliseconds.

An evolution records its preset in `RUN_DIR/config.json` and in the manifest of its best steps
(`RUN_DIR/best/steps/replay.json`, `dispatch.replay_manifest`); `simulate --objective
RUN_DIR/best/steps` reads it back so that the best objective replays exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

#: A preset's name, as the settings, `config.json` and `replay.json` record it.
PresetName = Literal["paper", "best"]


@dataclass(frozen=True)
class Preset:
    """How the dispatcher and the evolution are configured (see the module docstring). A preset
    is resolved from its name once, where the name enters (a flag, the settings, a manifest),
    and this object is passed down."""

    name: PresetName
    level1_mode: Literal["batch", "rounds"]
    library: str
    population: int
    iterations: int
    description: str


PRESETS: dict[str, Preset] = {
    "paper": Preset(
        "paper", "batch", "paper", 5, 10, "the paper's method: batch level 1, N=5, 10 iterations"
    ),
    "best": Preset(
        "best",
        "rounds",
        "best",
        10,
        40,
        "level 1 in rounds, chain-aware components, N=10, 40 iterations",
    ),
}


def get_preset(name: str) -> Preset:
    """The preset called `name` (a ValueError naming the presets for any other)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"preset must be one of {', '.join(PRESETS)}, got {name!r}") from None
