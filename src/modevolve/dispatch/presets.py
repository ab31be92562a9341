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


@dataclass(frozen=True)
class Preset:
    """How the dispatcher and the evolution are configured (see the module docstring)."""

    name: str
    level1_mode: str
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


#: The model block's addendum under level 1 in rounds (shown to an LLM after P_model).
ROUNDS_MODEL_NOTE = """How this objective is solved (level 1 in rounds):
- The solver minimises your objective exactly, then gives every taxi the one passenger of its
  assignment with the lowest linear cost, moves that taxi to the passenger's destination, and
  solves your objective again for the passengers left, until every passenger has a taxi.
- So `self.taxi[v].start_pos` and `self.taxi[v].arrival_time` are where and when taxi v really
  is free: after the passengers it already took in this decision step (its planned route end).
  `self.taxi[v].arrival_time + self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin]`
  is when it would reach p, and `max(that, self.passenger[p].arrTime) + self.distMatrix[
  self.passenger[p].origin][self.passenger[p].destination]` is when it would be free again:
  terms in these times price a taxi's chain of passengers.
- A term that compares passengers (costs that differ between passengers of the same taxi)
  decides which passenger a taxi takes first; a load term only spreads one round's passengers."""


def get_preset(name: str) -> Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"preset must be one of {', '.join(PRESETS)}, got {name!r}") from None
