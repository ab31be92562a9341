"""Default + RL-Seq (Nazari et al. 2018): training beats random orders, planning is valid."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

from modevolve.baselines import rl_seq
from modevolve.baselines.rl_seq import RLSeqPlanner, RLSeqSettings, SeqPolicy, random_instances
from modevolve.dispatch.sequencing import SequenceJob, evaluate_order
from modevolve.errors import ModevolveError
from modevolve.scenarios import make_scenario
from modevolve.sim import check_invariants, simulate
from tests.extras import import_or_skip

TINY = RLSeqSettings(
    hidden=32, iterations=60, batch=64, min_passengers=3, max_passengers=5, samples=4
)


def test_clear_error_without_torch(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "torch", None)  # `import torch` fails: not installed
    missing = r"which is not installed: pip install 'modevolve\[rl\]'"
    with pytest.raises(ModevolveError, match=missing):
        RLSeqPlanner(cache_dir=None)


@pytest.fixture(scope="module")
def policy(nyc) -> SeqPolicy:
    import_or_skip("torch")
    return rl_seq.train_rl_seq(nyc, TINY, np.random.default_rng(1), seed=1)


def test_trained_policy_beats_random_orders(policy, nyc) -> None:
    """60 REINFORCE steps (~1 s) take the greedy decode from ~1.0x to ~0.8x random's wait."""
    rng = np.random.default_rng(12345)  # held-out instances
    start, o, d, r = random_instances(nyc, 5, 200, rng, TINY.request_window_s)
    jobs = [SequenceJob(int(start[i]), 0, o[i], d[i], r[i]) for i in range(200)]
    no_search = dataclasses.replace(TINY, samples=0)
    greedy_only = dataclasses.replace(policy, settings=no_search)
    untrained = rl_seq.train_rl_seq(
        nyc, dataclasses.replace(no_search, iterations=0), np.random.default_rng(1)
    )
    learned = np.mean([s.total_wait for s in greedy_only.order_many(jobs, nyc.tt, 0)])
    searched = np.mean([s.total_wait for s in policy.order_many(jobs, nyc.tt, 0)])
    before = np.mean([s.total_wait for s in untrained.order_many(jobs, nyc.tt, 0)])
    rand = np.mean(
        [
            evaluate_order(
                j.start, 0, j.origins, j.dests, j.requests, nyc.tt, rng.permutation(5)
            ).total_wait
            for j in jobs
        ]
    )
    assert learned < 0.9 * rand
    assert learned < 0.9 * before
    assert searched <= learned


def test_training_is_deterministic_and_roundtrips(policy, nyc, tmp_path) -> None:
    torch = import_or_skip("torch")
    again = rl_seq.train_rl_seq(nyc, TINY, np.random.default_rng(1), seed=1)
    for a, b in zip(policy.net.state_dict().values(), again.net.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    policy.save(tmp_path / "p")
    loaded = SeqPolicy.load(tmp_path / "p.pt")
    assert loaded.settings == TINY and loaded.seed == 1 and loaded.city == "nyc"
    assert loaded.versions == policy.versions and policy.versions["training_version"] >= 2
    start, o, d, r = random_instances(nyc, 4, 20, np.random.default_rng(1), (-300, 300))
    jobs = [SequenceJob(int(start[i]), 50, o[i], d[i], r[i] + 50) for i in range(20)]
    assert policy.order_many(jobs, nyc.tt, 7) == loaded.order_many(jobs, nyc.tt, 7)


def test_planner_runs_valid_and_deterministic(policy, nyc) -> None:
    sc = make_scenario(nyc, 40, 8, 900, seed=3)
    res = simulate(sc, RLSeqPlanner(policy))
    assert check_invariants(res) == []
    assert simulate(sc, RLSeqPlanner(policy)).total_wait_s == res.total_wait_s
