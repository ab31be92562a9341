"""Every method of `modevolve simulate --method`: one code path for the CLI, the experiments and
the library. Dispatchers live in `dispatch/`, baselines in `baselines/`; this module names them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from modevolve.errors import ModevolveError

if TYPE_CHECKING:
    from modevolve.scenarios import Scenario
    from modevolve.sim import Planner, SimResult

#: The dispatch-level methods (`modevolve.dispatch.registry.DISPATCHERS`, kept equal by a test),
#: named here so that listing the methods does not import the solver stack.
DISPATCH_METHODS: dict[str, str] = {
    "two-level": "the paper's two-level dispatcher with a level-1 objective (--objective)",
    "greedy": "nearest-available-taxi greedy, FIFO by request time",
}
#: The manual objectives' names (`modevolve.dispatch.objectives.MANUAL_OBJECTIVES`, kept equal by
#: a test), for help texts that must not import the solver stack.
MANUAL_OBJECTIVE_NAMES: tuple[str, ...] = (
    "distance",
    "distance-utilization",
    "temporal-utilization",
    "default",
    "first-job-wait",
)

METHODS: dict[str, str] = {
    **DISPATCH_METHODS,
    "insertion": "batch cheapest insertion + relocate local search (FleetPy / MATSim-DRT style)",
    "full-rl": "Full RL (Xu et al. 2018): TD(0) value table, max-advantage matching "
    "(trains on first use, cached)",
    "rl-seq": "default objective + learned pointer sequencing (Nazari et al. 2018); "
    "needs modevolve[rl]",
    "clairvoyant": "reference, not a policy: all requests known at t=0, planned once",
    "funsearch": "FunSearch-style LLM-only search of a priority function (20 samples, islands)",
    "eoh": "EoH-style LLM-only search of thought + priority function (population 5, 10 gens)",
}


def make_planner(
    method: str = "two-level",
    *,
    scenario: Scenario | None = None,
    seed: int = 0,
    model: str | None = None,
    proposer: str = "auto",
    population: int | None = None,
    iterations: int | None = None,
    semantics: str = "paper",
    **options: Any,
) -> Planner:
    """The planner of a method; `options` go to the two-level dispatcher (objective, tie_seed...).

    `model` is a saved Full RL table or RL-Seq policy; without it they train on first use.
    FunSearch and EoH search on `scenario` first (with `proposer`: offline, llm or auto) and
    return a planner with the best priority function found.
    """
    if method in DISPATCH_METHODS:
        from modevolve.dispatch.registry import make_dispatcher
        from modevolve.solvers import require_backend

        require_backend(str(options.get("backend", "highs")))
        return make_dispatcher(method, **options)
    if method == "insertion":
        from modevolve.baselines.insertion import InsertionPlanner

        return InsertionPlanner()
    if method == "full-rl":
        from modevolve.baselines.full_rl import FullRLPlanner

        return FullRLPlanner.load(model) if model else FullRLPlanner(seed=seed)
    if method == "rl-seq":
        from modevolve.baselines.rl_seq import RLSeqPlanner

        return RLSeqPlanner.load(model) if model else RLSeqPlanner(seed=seed)
    if method == "clairvoyant":
        from modevolve.baselines.clairvoyant import ClairvoyantPlanner

        if scenario is None:
            raise ModevolveError("method 'clairvoyant' needs the scenario")
        return ClairvoyantPlanner(scenario)
    if method in ("funsearch", "eoh"):
        from modevolve.baselines.llm_search import make_search_planner

        if scenario is None:
            raise ModevolveError(f"method {method!r} searches on the scenario first: pass it")
        return make_search_planner(
            method,
            scenario,
            proposer,
            seed=seed,
            population=population,
            iterations=iterations,
            semantics=semantics,
        )
    raise ModevolveError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def run_method(
    scenario: Scenario,
    method: str = "two-level",
    *,
    semantics: str = "paper",
    interval: int | None = None,
    seed: int = 0,
    model: str | None = None,
    **options: Any,
) -> SimResult:
    """Simulate `method` on `scenario`. The clairvoyant reference plans once with every request
    known at t=0 (its own simulation); every other method goes through `simulate`."""
    if method == "clairvoyant":
        from modevolve.baselines.clairvoyant import simulate_clairvoyant

        return simulate_clairvoyant(scenario)
    from modevolve.sim import simulate

    planner = make_planner(
        method, scenario=scenario, seed=seed, model=model, semantics=semantics, **options
    )
    return simulate(scenario, planner, semantics=semantics, interval=interval)
