"""A search run of the `heldout` suite: search on the run's training instances at its budget,
select on the validation instances, score the returned policy on every test instance.

The hybrid (`ours`, `ours-best`) runs `evolve(..., held_out=..., budget=...)` in the run's
evolve directory (resumable); FunSearch and EoH run their search on a `SetTask` (issue 22,
docs/policies.md). The result's `heldout` holds the keys of `instance_sets.HELD_OUT_KEYS` (the
test waits per scenario seed) and `metrics.mean_wait_min` is the test mean, so that a report
that reads only metrics reads the held-out number.

`policy_simulation` is a per-instance run whose `source` is such a hybrid search: the search's
returned policy applied to the run's test instance with the run's repositioning policy (Ours
(best) + the rebalancing LP), as `simulate --objective RUN_DIR` applies it without.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from modevolve.cities import load_city
from modevolve.errors import ModevolveError
from modevolve.evolve import EvolveSettings, evolve
from modevolve.evolve.executor import LocalExecutor
from modevolve.evolve.heldout import HeldOut
from modevolve.evolve.policy import apply_policy, read_policy
from modevolve.experiments.benchdir import BenchDir
from modevolve.experiments.suites import RunSpec
from modevolve.instance_sets import HELD_OUT_KEYS, InstanceSets, set_scenarios
from modevolve.proposers.factory import make_proposer
from modevolve.registry import method_info, search_planner
from modevolve.scenarios import Scenario
from modevolve.sim import SimResult

#: The result keys of a held-out search run besides `HELD_OUT_KEYS`.
EXTRA_KEYS = ("budget", "validation_simulations", "test_simulations")


def run_heldout_search(spec: RunSpec, out_dir: Path, llm_config: str | None) -> dict[str, Any]:
    """Run the search of `spec` (which has `sets` and `budget`) and return its result's
    `metrics`, `heldout` and `timing` parts."""
    if spec.sets is None or spec.budget is None:
        raise ModevolveError(f"run {spec.run_id}: a held-out run needs sets and a budget")
    sets = InstanceSets(*spec.sets)
    info = method_info(spec.method)
    if "preset" in info.options:
        summary = _evolve(spec, sets, out_dir, llm_config)
    else:
        summary = _search(spec, sets)
    held = {k: summary.get(k) for k in (*HELD_OUT_KEYS, *EXTRA_KEYS)}
    held["proposer"] = spec.proposer or "offline"
    if held["test_mean_wait_min"] is None:
        raise ModevolveError(f"run {spec.run_id}: the returned policy has no test score")
    return {
        "metrics": {"mean_wait_min": float(held["test_mean_wait_min"])},
        "heldout": held,
        "timing": {"search_wall_s": float(summary.get("wall_s") or 0.0)},
    }


def _evolve(spec: RunSpec, sets: InstanceSets, out_dir: Path, llm_config: str | None) -> Any:
    """The hybrid on instance sets: its summary (a dict)."""
    preset = str(method_info(spec.method).options["preset"])
    settings = EvolveSettings(seed=spec.run, semantics=spec.semantics, preset=preset)  # type: ignore[arg-type]
    held_out = HeldOut.build(load_city(spec.city), spec.scenario, sets)
    rd = BenchDir(out_dir).evolve_dir(spec.run_id)
    proposer = make_proposer(
        spec.proposer or "offline",
        seed=spec.run,
        llm_config=llm_config,
        llm_overrides={"temperature": settings.temperature},
        cache_dir=rd.llm_cache_dir,
    )
    inner = LocalExecutor("serial", 1)
    try:
        evo = evolve(
            held_out.train[0],
            proposer,
            settings,
            rd.root,
            resume=rd.has_config(),
            executor=inner,
            meta={"bench_run_id": spec.run_id},
            held_out=held_out,
            budget=spec.budget,
        )
    finally:
        inner.close()
    return dict(evo.summary)


def _search(spec: RunSpec, sets: InstanceSets) -> dict[str, Any]:
    """FunSearch / EoH on instance sets: the `SetSearchResult`'s summary."""
    from modevolve.baselines.llm_search.sets import SetTask

    task = SetTask(
        set_scenarios(spec.city, spec.scenario, sets.train),
        set_scenarios(spec.city, spec.scenario, sets.validate),
        set_scenarios(spec.city, spec.scenario, sets.test),
        spec.budget,
    )
    searched = search_planner(
        spec.method,
        scenario=task.train[0],
        seed=spec.run,
        proposer=spec.proposer or "offline",
        semantics=spec.semantics,
        sets=task,
    )
    found: Any = searched.found  # a SetSearchResult (searched on `task`)
    summary: dict[str, Any] = found.summary()
    return summary


def policy_simulation(
    spec: RunSpec, scenario: Scenario, out_dir: Path, llm_config: str | None
) -> tuple[SimResult, dict[str, Any]]:
    """The policy of `spec.source` (a held-out hybrid search whose result the caller found) on
    `scenario`, composed with `spec.reposition`; its proposer is the search's (offline: its
    seed; an LLM: its reply cache first, new states cost calls)."""
    src = spec.source
    if src is None or src.sets is None or "preset" not in method_info(src.method).options:
        raise ModevolveError(f"run {spec.run_id}: its source must be a held-out hybrid search")
    rd = BenchDir(out_dir).evolve_dir(src.run_id)
    policy = read_policy(rd.root)
    proposer = make_proposer(
        "offline" if policy.offline else "llm",
        seed=policy.settings.seed,
        llm_config=llm_config,
        llm_overrides={"temperature": policy.settings.temperature},
        cache_dir=rd.llm_cache_dir,
    )
    applied = apply_policy(policy, scenario, proposer, reposition=spec.reposition)
    extra = {"policy": {"source": src.run_id, "llm_calls": applied.llm_calls}}
    return applied.result, extra
