"""Default + RL-Seq: level 1 with the paper's default objective, level 2 by a learned policy.

Following the paper's appendix ("Baseline Methods") and Nazari et al. (2018): an attention pointer
policy without glimpse (`modevolve.baselines._pointer`) orders one taxi's passengers from
travel-time features (travel times from and to every zone of the taxi's start and of each
passenger's origin and destination, request times relative to the taxi's free time). It is
trained by REINFORCE on random single-taxi instances drawn from the city's distribution (start
zone uniform, OD pairs from the OD frequency, request times uniform in `request_window_s` around
the free time), the total wait (eq:2nd_0) as cost, with a greedy-rollout (self-critical) or
moving-average baseline. At inference a search picks the order: the greedy decode and `samples`
sampled orders, each evaluated exactly (`evaluate_order`), the best kept (ties: smallest order).

PyTorch is an optional extra: `pip install 'modevolve[rl]'`. Training runs on the CPU, in
float64 with weights and scores on a grid and every random draw from NumPy (`_pointer`), so the
policy and its orders are the same on any CPU (docs/reproducibility.md).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from modevolve.atomic import atomic_open
from modevolve.baselines import cache
from modevolve.cities import City
from modevolve.dispatch.assignment import AssignmentSettings
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.sequencing import SequenceJob, SequenceResult, evaluate_order
from modevolve.dispatch.two_level import TwoLevelDispatcher, level2_jobs, level2_routes
from modevolve.optional import import_optional
from modevolve.registry import RL, PlannerRequest
from modevolve.sim import Plan, PlanningState

__all__ = [
    "TRAINING_VERSION",
    "RLSeqPlanner",
    "RLSeqSettings",
    "SeqPolicy",
    "random_instances",
    "require_torch",
    "train_rl_seq",
]

BASELINES = ("greedy", "average")
#: Bumped whenever training changes what it learns (tests/baselines/test_training_version.py
#: holds a hash of this module's and `_pointer`'s code): cached policies of another version are
#: retrained.
TRAINING_VERSION = 2
#: RL-Seq's training depends on these libraries besides Python.
LIBRARIES = ("numpy", "torch")


def require_torch() -> Any:
    """The `torch` module, or a clear error naming the extra to install (or, for an installed
    but broken PyTorch, the reinstall)."""
    return import_optional("torch", "RL-Seq needs PyTorch (the `rl` extra)", RL.install())


@dataclass(frozen=True)
class RLSeqSettings:
    """Policy size, training budget (`iterations` batches of `batch` instances with 2..
    `max_passengers` passengers), inference search (`samples` sampled orders + greedy) and the
    torch CPU threads used while training (1 is fastest for this small model)."""

    hidden: int = 64
    iterations: int = 500
    batch: int = 128
    lr: float = 1e-3
    min_passengers: int = 2
    max_passengers: int = 8
    request_window_s: tuple[int, int] = (-300, 300)
    baseline: str = "greedy"
    ema: float = 0.9
    samples: int = 32
    threads: int = 1

    def __post_init__(self) -> None:
        lo, hi = self.request_window_s
        checks = (
            ("hidden", self.hidden > 0, "> 0"),
            ("iterations", self.iterations >= 0, ">= 0"),
            ("batch", self.batch > 0, "> 0"),
            ("lr", self.lr > 0, "> 0"),
            ("min_passengers", 1 <= self.min_passengers <= self.max_passengers, "in 1..max"),
            ("request_window_s", lo <= hi, "(low, high) with low <= high"),
            ("baseline", self.baseline in BASELINES, f"one of {BASELINES}"),
            ("ema", 0 <= self.ema < 1, "in [0, 1)"),
            ("samples", self.samples >= 0, ">= 0"),
            ("threads", self.threads >= 1, ">= 1"),
        )
        for name, ok, want in checks:
            if not ok:
                raise ValueError(f"RLSeqSettings.{name} must be {want}, got {getattr(self, name)}")
        object.__setattr__(self, "request_window_s", (int(lo), int(hi)))


def random_instances(
    city: City, n: int, batch: int, rng: np.random.Generator, window: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`batch` single-taxi instances of n passengers: start (B,), origin, dest, request (B, n);
    the taxi is free at time 0."""
    z = city.n_zones
    probs = city.od_frequency.ravel() / city.od_frequency.sum()
    start = rng.integers(0, z, size=batch)
    pairs = rng.choice(z * z, size=(batch, n), p=probs)
    req = rng.integers(window[0], window[1] + 1, size=(batch, n))
    return start, pairs // z, pairs % z, req


@dataclass(eq=False)
class SeqPolicy:
    """A trained pointer policy for one city, with its provenance."""

    net: Any
    city: str
    zone_ids: tuple[int, ...]
    settings: RLSeqSettings
    seed: int | None = None
    fingerprint: str = ""
    train_s: float = 0.0
    meta: dict[str, object] = field(default_factory=dict)
    versions: dict[str, object] = field(default_factory=dict)

    def save(self, path: str | Path) -> Path:
        """Write `path` (.pt, the weights) and `path` with suffix .json (metadata)."""
        torch = require_torch()
        path = cache.artifact_path(path, ".pt")
        with atomic_open(path, binary=True) as fh:
            torch.save(self.net.state_dict(), fh)
        cache.write_meta(
            path, "rl-seq", self, zone_ids=list(self.zone_ids), fingerprint=self.fingerprint
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> SeqPolicy:
        torch = require_torch()
        from modevolve.baselines._pointer import PointerNet  # optional extra (torch)

        path = Path(path).with_suffix(".pt")
        meta = cache.read_meta(path, "policy weights or their .json metadata")
        raw = dict(meta.pop("settings"))
        raw["request_window_s"] = tuple(raw["request_window_s"])
        settings = RLSeqSettings(**raw)
        zone_ids = tuple(int(z) for z in meta.pop("zone_ids"))
        net = PointerNet(len(zone_ids), settings.hidden)
        net.load_state_dict(torch.load(path, weights_only=True))
        net.eval()
        known = ("city", "fingerprint", "seed", "train_s", "method", "versions")
        vals = {k: meta.pop(k, None) for k in known}
        return cls(
            net,
            str(vals["city"]),
            zone_ids,
            settings,
            vals["seed"],
            str(vals["fingerprint"] or ""),
            float(vals["train_s"] or 0.0),
            meta,
            dict(vals["versions"] or {}),
        )

    def order_many(
        self, jobs: list[SequenceJob], tt: np.ndarray, seed: int
    ) -> list[SequenceResult]:
        """Best of greedy + `samples` sampled orders per job, by exact evaluation."""
        torch = require_torch()
        threads = torch.get_num_threads()
        torch.set_num_threads(self.settings.threads)
        try:
            return self._order_many(torch, jobs, tt, seed)
        finally:
            torch.set_num_threads(threads)

    def _order_many(
        self, torch: Any, jobs: list[SequenceJob], tt: np.ndarray, seed: int
    ) -> list[SequenceResult]:
        out: list[SequenceResult | None] = [None] * len(jobs)
        k = self.settings.samples + 1
        rng = np.random.default_rng(seed)
        ttt = torch.from_numpy(np.asarray(tt, dtype=np.float64).copy())
        by_n: dict[int, list[int]] = {}
        for i, job in enumerate(jobs):
            by_n.setdefault(len(job.origins), []).append(i)
        for n, ids in sorted(by_n.items()):
            if n <= 1:
                for i in ids:
                    out[i] = _evaluate(jobs[i], tt, list(range(n)), "rl-seq")
                continue
            start = torch.tensor([jobs[i].start for i in ids]).repeat_interleave(k)
            o = torch.tensor([jobs[i].origins for i in ids]).repeat_interleave(k, dim=0)
            d = torch.tensor([jobs[i].dests for i in ids]).repeat_interleave(k, dim=0)
            r = torch.tensor([[q - jobs[i].t0 for q in jobs[i].requests] for i in ids])
            r = r.repeat_interleave(k, dim=0).double()
            with torch.no_grad():
                g, _, _ = self.net.rollout(ttt, start[::k], o[::k], d[::k], r[::k], greedy=True)
                orders = g.repeat_interleave(k, dim=0)
                if k > 1:
                    u = torch.from_numpy(rng.random((len(ids) * k, n)))
                    s, _, _ = self.net.rollout(ttt, start, o, d, r, greedy=False, uniforms=u)
                    keep = torch.arange(len(ids) * k) % k != 0
                    orders[keep] = s[keep]
            arr = orders.numpy().reshape(len(ids), k, n)
            for row, i in enumerate(ids):
                cands = [_evaluate(jobs[i], tt, arr[row, c].tolist(), "rl-seq") for c in range(k)]
                out[i] = min(cands, key=lambda res: (res.total_wait, res.order))
        return [res for res in out if res is not None]


def _evaluate(job: SequenceJob, tt: np.ndarray, order: list[int], method: str) -> SequenceResult:
    return evaluate_order(
        job.start, job.t0, job.origins, job.dests, job.requests, tt, order, method=method
    )


def train_rl_seq(
    city: City | str,
    settings: RLSeqSettings,
    rng: np.random.Generator,
    *,
    seed: int | None = None,
) -> SeqPolicy:
    """REINFORCE on random instances (module docstring); `seed` is recorded in the metadata.

    Weights are initialised from `rng` and sampling draws its uniforms from `rng`: torch's
    generators are never used; weights are snapped to the grid after every step (`_pointer`).
    """
    torch = require_torch()
    city = cache.as_city(city)
    s = settings
    threads = torch.get_num_threads()
    torch.set_num_threads(s.threads)
    try:
        policy: SeqPolicy = _train(torch, city, s, rng, seed)
        return policy
    finally:
        torch.set_num_threads(threads)


def _train(
    torch: Any, city: City, s: RLSeqSettings, rng: np.random.Generator, seed: int | None
) -> SeqPolicy:
    from modevolve.baselines._pointer import PointerNet  # optional extra (torch)

    t0 = time.perf_counter()
    net = PointerNet(city.n_zones, s.hidden)
    net.init_weights(rng)
    opt = torch.optim.Adam(net.parameters(), lr=s.lr, foreach=False)
    tt = torch.from_numpy(city.tt.astype(np.float64))
    avg: float | None = None
    costs = []
    for _ in range(s.iterations):
        n = int(rng.integers(s.min_passengers, s.max_passengers + 1))
        start, o, d, r = (
            torch.as_tensor(a) for a in random_instances(city, n, s.batch, rng, s.request_window_s)
        )
        r = r.double()
        net.train()
        u = torch.from_numpy(rng.random((s.batch, n)))
        _, logp, wait = net.rollout(tt, start, o, d, r, greedy=False, uniforms=u)
        cost = wait / 60.0
        if s.baseline == "greedy":
            with torch.no_grad():
                base = net.rollout(tt, start, o, d, r, greedy=True)[2] / 60.0
        else:
            mean = float(cost.mean())
            avg = mean if avg is None else s.ema * avg + (1 - s.ema) * mean
            base = torch.full_like(cost, avg)
        loss = ((cost - base).detach() * logp).mean()
        opt.zero_grad()
        loss.backward()  # type: ignore[no-untyped-call, unused-ignore]
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()
        net.snap_weights()
        costs.append(float(cost.mean()) / n)
    net.eval()
    meta: dict[str, object] = {"train_wait_min_per_passenger_last20pct": cache.tail_mean(costs)}
    train_s = time.perf_counter() - t0
    versions = cache.training_versions(TRAINING_VERSION, LIBRARIES)
    fingerprint = cache.city_fingerprint(city)
    return SeqPolicy(net, city.name, city.zone_ids, s, seed, fingerprint, train_s, meta, versions)


def load_or_train(
    city: City, settings: RLSeqSettings, seed: int, cache_dir: str | Path | None
) -> SeqPolicy:
    """The cached policy for (city, settings, seed), trained (and cached) when missing."""
    versions = cache.training_versions(TRAINING_VERSION, LIBRARIES)
    path = cache.cache_path(city, settings, seed, cache_dir, ".pt", versions)
    train = partial(train_rl_seq, city, settings, np.random.default_rng(seed), seed=seed)
    return cache.load_or_train_model(path, SeqPolicy.load, train, versions)


class RLSeqPlanner:
    """Level 1: the default objective (`TwoLevelDispatcher.assign`); level 2: the policy.

    With `policy=None` it is trained on first use for the first state's city (`settings`,
    `seed`), read from / written to `cache_dir` (default `cache_root() / "rl_seq"`; None: no
    cache). Sampling at step k uses a generator seeded by (seed, k): runs are deterministic.
    """

    name = "rl-seq"

    def __init__(
        self,
        policy: SeqPolicy | None = None,
        *,
        settings: RLSeqSettings | None = None,
        seed: int = 0,
        cache_dir: str | Path | None = "default",
        assignment: AssignmentSettings | None = None,
    ) -> None:
        require_torch()
        self.policy = policy
        self.settings = policy.settings if policy is not None else settings or RLSeqSettings()
        self.seed = seed
        self.cache_dir = cache.cache_dir_of(cache_dir, "rl_seq")
        self.level1 = TwoLevelDispatcher(manual_objective("default"), assignment=assignment)

    @classmethod
    def load(cls, path: str | Path, **kw: Any) -> RLSeqPlanner:
        return cls(SeqPolicy.load(path), **kw)

    def policy_for(self, city: City) -> SeqPolicy:
        if self.policy is not None:
            cache.check_city("RL-Seq policy", self.policy.city, self.policy.zone_ids, city)
            return self.policy
        self.policy = load_or_train(city, self.settings, self.seed, self.cache_dir)
        return self.policy

    def plan(self, state: PlanningState) -> Plan:
        policy = self.policy_for(state.city)
        p = AssignmentProblem.from_state(state)
        t0 = time.perf_counter()
        a = self.level1.assign(state, p)
        t1 = time.perf_counter()
        jobs, taxis = level2_jobs(p, a.taxi_of)
        step_seed = int(np.random.SeedSequence([self.seed, state.step]).generate_state(1)[0])
        seqs = policy.order_many(jobs, p.tt, step_seed)
        routes = level2_routes(p, taxis, seqs)
        stats = {
            "level1_s": t1 - t0,
            "level2_s": time.perf_counter() - t1,
            "level1_status": a.status,
            "planned_wait_s": sum(res.total_wait for res in seqs),
            "max_route_len": max((len(res.order) for res in seqs), default=0),
            "fallbacks": int(a.fallback is not None),
        }
        return Plan(routes, stats)


def rl_seq_planner(request: PlannerRequest) -> RLSeqPlanner:
    """Factory of the `rl-seq` method: the saved policy `request.model`, else trained."""
    if request.model:
        return RLSeqPlanner.load(request.model)
    return RLSeqPlanner(seed=request.seed)
