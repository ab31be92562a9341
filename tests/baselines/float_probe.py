"""Train and dispatch both learned baselines on small settings; print a JSON digest of every
number that could differ (tables, weights, orders, waits). Run by test_float_independence.py in
subprocesses with NumPy's / PyTorch's vectorised kernels enabled and disabled.

`python float_probe.py` prints {"full-rl": ..., "rl-seq": ...} (rl-seq absent without torch);
`--perturb` moves every float input (settings, then the trained model's weights) by 1 ulp.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from typing import Any

import numpy as np

from modevolve.baselines.full_rl import FullRLPlanner, FullRLSettings, train_full_rl
from modevolve.cities import load_city
from modevolve.optional import available
from modevolve.scenarios import make_scenario, suite_scenario
from modevolve.sim import simulate

FULL_RL = FullRLSettings(episodes=30, shapes=((35, 60, 600), (50, 60, 900)))


def up(x: float) -> float:
    """The next float above `x` (1 ulp)."""
    return float(np.nextafter(x, np.inf))


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def waits(result: Any) -> list[list[int]]:
    return [[r.id, r.vehicle, r.wait] for r in result.records]


def full_rl(perturb: bool) -> dict[str, Any]:
    city = load_city("nyc")
    s = FULL_RL
    if perturb:
        s = dataclasses.replace(
            s, gamma=up(s.gamma), alpha=up(s.alpha), wait_scale_s=up(s.wait_scale_s)
        )
    table = train_full_rl(city, s, np.random.default_rng(0), seed=0)
    values = table.values.tobytes()
    if perturb:
        table.values[:] = np.nextafter(table.values, np.inf)
    res = simulate(suite_scenario(city, "S1"), FullRLPlanner(table))
    return {"values": digest(values), "waits": waits(res), "total_wait_s": res.total_wait_s}


def rl_seq(perturb: bool) -> dict[str, Any]:
    import torch

    from modevolve.baselines.rl_seq import RLSeqPlanner, RLSeqSettings, train_rl_seq

    city = load_city("nyc")
    s = RLSeqSettings(hidden=16, iterations=15, batch=16, min_passengers=3, max_passengers=5)
    s = dataclasses.replace(s, samples=4, lr=up(s.lr) if perturb else s.lr)
    policy = train_rl_seq(city, s, np.random.default_rng(0), seed=0)
    weights = b"".join(t.numpy().tobytes() for t in policy.net.state_dict().values())
    if perturb:
        with torch.no_grad():
            for p in policy.net.parameters():
                p.copy_(torch.nextafter(p, torch.full_like(p, float("inf"))))
    sc = make_scenario(city, 40, 8, 900, seed=3)
    res = simulate(sc, RLSeqPlanner(policy))
    return {"weights": digest(weights), "waits": waits(res), "total_wait_s": res.total_wait_s}


def main(argv: list[str]) -> None:
    perturb = "--perturb" in argv
    out = {"full-rl": full_rl(perturb)}
    if available("torch"):
        out["rl-seq"] = rl_seq(perturb)
    print(json.dumps(out, sort_keys=True))


if __name__ == "__main__":
    main(sys.argv[1:])
