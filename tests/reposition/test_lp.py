"""The rebalancing transportation problem: optimal (against enumeration) and whole on small
cases; targets from the Poisson tails."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from modevolve.reposition.lp import rebalance, unmet_cost
from modevolve.reposition.policy import Rebalancing

TT = np.array([[0, 300, 500, 700], [320, 0, 250, 400], [480, 260, 0, 245], [690, 410, 250, 0]])


def brute_force(surplus, deficit, tt):
    """The least cost over every whole flow from surplus to deficit zones."""
    src = [i for i in range(len(surplus)) if surplus[i] > 0]
    dst = [j for j in range(len(deficit)) if deficit[j] > 0]
    pairs = [(i, j) for i in src for j in dst]
    best = None
    ranges = [range(min(surplus[i], deficit[j]) + 1) for i, j in pairs]
    for flows in itertools.product(*ranges):
        out = {i: sum(f for (a, _), f in zip(pairs, flows, strict=True) if a == i) for i in src}
        inn = {j: sum(f for (_, b), f in zip(pairs, flows, strict=True) if b == j) for j in dst}
        if any(out[i] > surplus[i] for i in src) or any(inn[j] > deficit[j] for j in dst):
            continue
        cost = sum(tt[i][j] * f for (i, j), f in zip(pairs, flows, strict=True))
        cost += unmet_cost(tt) * sum(deficit[j] - inn[j] for j in dst)
        best = cost if best is None else min(best, cost)
    return best


@pytest.mark.parametrize(
    ("surplus", "deficit"),
    [
        ([3, 0, 0, 1], [0, 2, 1, 0]),
        ([2, 2, 0, 0], [0, 0, 2, 3]),  # not enough surplus: one deficit unmet
        ([0, 3, 0, 0], [1, 0, 1, 1]),
        ([1, 0, 2, 0], [0, 2, 0, 1]),
    ],
)
def test_lp_is_optimal_and_whole(surplus, deficit) -> None:
    plan = rebalance(np.array(surplus), np.array(deficit), TT)
    assert plan.flows.dtype.kind == "i" and (plan.flows >= 0).all()
    assert (plan.flows.sum(axis=1) <= surplus).all()
    assert (plan.flows.sum(axis=0) <= deficit).all()
    moved = int((plan.flows * TT).sum())
    assert moved == plan.cost_s
    assert plan.unmet == sum(deficit) - int(plan.flows.sum())
    assert plan.unmet == max(sum(deficit) - sum(surplus), 0)
    assert moved + unmet_cost(TT) * plan.unmet == brute_force(surplus, deficit, TT)


def test_nearest_surplus_goes() -> None:
    plan = rebalance(np.array([1, 1, 0, 0]), np.array([0, 0, 0, 1]), TT)
    assert plan.flows[1, 3] == 1 and plan.flows.sum() == 1 and plan.cost_s == 400


def test_targets_follow_poisson_tails() -> None:
    """P(N >= 1) for mean 2 is 0.86, P(N >= 2) 0.59, P(N >= 3) 0.32; for mean 0.2: 0.18."""
    policy = Rebalancing("t", threshold=0.3)
    assert policy.targets(np.array([2.0, 0.2]), 10).tolist() == [3, 0]
    assert policy.targets(np.array([2.0, 0.2]), 2).tolist() == [2, 0]
    assert Rebalancing("t", threshold=0.0).targets(np.array([2.0, 0.2]), 5).tolist() == [4, 1]
