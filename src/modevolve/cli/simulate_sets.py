"""`simulate --method funsearch|eoh` on instance sets (`--train-seeds`, `--validate-seeds`,
`--test-seeds`, `--budget`) and its policy (`--save-policy DIR`; `simulate --objective DIR`
applies a saved priority function to any instance)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from modevolve.errors import ModevolveError
from modevolve.instance_sets import HELD_OUT_KEYS, InstanceSets, set_scenarios
from modevolve.scenarios import Scenario
from modevolve.sim import Semantics

if TYPE_CHECKING:  # the searches load when a search runs, not with the command
    from modevolve.baselines.llm_search.policy import PriorityPolicy
    from modevolve.baselines.llm_search.search import SearchResult
    from modevolve.baselines.llm_search.sets import SetSearchResult, SetTask

console = Console()

#: The options of a search on instance sets, as the messages name them.
SET_FLAGS = "--train-seeds, --validate-seeds, --test-seeds, --budget and --save-policy"
#: `modevolve.baselines.llm_search.policy.POLICY_FILE`, named here so that telling a saved
#: priority function from a run directory loads no search.
POLICY_FILE = "priority-policy.json"


def is_priority_policy(objective: str) -> bool:
    """`--objective` names a folder of `--save-policy` (it holds `POLICY_FILE`)."""
    return (Path(objective) / POLICY_FILE).is_file()


def load_priority_policy(objective: str) -> PriorityPolicy:
    """The priority function saved in the folder `objective`."""
    from modevolve.baselines.llm_search.policy import load_policy

    return load_policy(objective)


def set_task(
    sets: InstanceSets,
    budget: int | None,
    scenario: Scenario,
    *,
    city: str | None,
    shape: str,
    horizon: int | None,
) -> SetTask | None:
    """The instance sets of a search (`--train-seeds` etc. of `shape`; with `--budget` alone
    the search scenario is the one training instance), or None when none of the options is
    given (the search runs as it always did)."""
    if not sets.active and budget is None:
        return None
    from modevolve.baselines.llm_search.sets import SetTask  # loaded only when a search runs

    if not sets.active:
        return SetTask((scenario,), budget=budget)
    where = city or scenario.city.name
    return SetTask(
        set_scenarios(where, shape, sets.train, horizon),
        set_scenarios(where, shape, sets.validate, horizon),
        set_scenarios(where, shape, sets.test, horizon),
        budget,
    )


def print_sets(found: SetSearchResult) -> None:
    """The returned priority function's mean wait (min) on each instance set."""
    s = found.held_out()
    table = Table(title="returned priority function on the instance sets")
    for col in ("set", "scenario seeds", "mean wait (min)"):
        table.add_column(col, justify="right" if col.startswith("mean") else "left")
    for name, key in (("train", "train"), ("validate", "validate"), ("test", "test")):
        seeds = found.task.to_dict()[key]
        value = s[f"{name}_mean_wait_min"]
        if seeds:
            shown = ", ".join(str(x) for x in seeds[:8]) + (" ..." if len(seeds) > 8 else "")
            table.add_row(name, shown, "-" if value is None else f"{value:.2f}")
    console.print(table)
    budget = f" of {found.task.budget}" if found.task.budget is not None else ""
    console.print(
        f"{s['evaluations']}{budget} training simulations, {s['llm_calls']} LLM calls "
        f"({found.proposer}); validation {len(found.candidates) * len(found.task.validate)} "
        f"and test {len(found.test_waits)} simulations apart"
    )


def set_extra(found: Any) -> dict[str, Any]:
    """The summary keys a search on sets adds (`SetSearchResult.summary`'s held-out part)."""
    from modevolve.baselines.llm_search.sets import SetSearchResult

    if not isinstance(found, SetSearchResult):
        return {}
    s = found.summary()
    keys = (
        *HELD_OUT_KEYS,
        "budget",
        "sets",
        "validation_simulations",
        "test_simulations",
        "prompt_tokens",
        "completion_tokens",
    )
    return {k: s[k] for k in keys}


def write_policy(
    folder: Path,
    found: SearchResult | SetSearchResult,
    *,
    method: str,
    semantics: Semantics,
    interval: int,
    city: str,
    shape: str,
    seed: int,
) -> Path:
    """Save the returned priority function to `folder` (`policy.save_policy`)."""
    from modevolve.baselines.llm_search.policy import PriorityPolicy, save_policy
    from modevolve.baselines.llm_search.sets import SetSearchResult

    origin: dict[str, Any] = {"proposer": found.proposer, "seed": seed}
    if isinstance(found, SetSearchResult):
        origin.update(set_extra(found))
    else:
        origin.update(scenario=found.scenario, best_fitness_min=found.best_fitness)
    policy = PriorityPolicy(
        code=found.best.code,
        thought=found.best.thought,
        semantics=semantics,
        interval=interval,
        rule="best-pair",
        city=city,
        shape=shape,
        method=method,
        origin=origin,
    )
    path = save_policy(folder, policy)
    console.print(escape(f"policy (the priority function) saved to {folder}"))
    return path


def refuse_sets(method: str) -> ModevolveError:
    return ModevolveError(f"{SET_FLAGS} apply to a search method (funsearch, eoh), not {method!r}")
