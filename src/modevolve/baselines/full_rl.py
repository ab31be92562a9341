"""Full RL: learning-and-planning order dispatch (Xu et al. 2018, KDD), as the paper adapts it.

A tabular state value V(zone, time bin) of one taxi is learned by TD(0) from simulated episodes;
at each decision step taxi i and passenger j are scored by the advantage (paper, appendix
"Baseline Methods")

    A(i, j) = gamma^(dt_ij / bin) V(s'_ij) - V(s_i) + R(j),   R(j) = -wait_ij / wait_scale,

s_i = (zone, bin of the time the taxi is free), s'_ij = (destination of j, bin of its drop-off),
dt_ij the time from free to drop-off, and matched by a bipartite assignment maximising the total
advantage (scipy `linear_sum_assignment`). A plan must route every passenger, so rounds repeat
with the matched taxis moved to their drop-off states while passengers remain. The reward is the
negative wait of the served order instead of Xu et al.'s order value (the paper's change), paid at
once rather than spread over the trip. States at or after `n_bins * bin_s` are terminal (V = 0).

Training episodes are scenarios drawn from the city's distribution (`make_scenario` with shapes
from the paper's suite and seeds from [TRAIN_SEED_MIN, TRAIN_SEED_MAX), disjoint from the suite's
seeds 2026..2034), simulated in `paper` semantics with the current table (plus Gaussian noise on
the advantages for exploration); each run's driven trajectories give one transition per served
order (s -> s', reward -R, duration dt), per idle gap (reward 0) and per taxi's end of work (to the
terminal state). Updates sweep each episode backward in time, as Xu et al.'s policy evaluation.

Every number that decides a match is the same on any IEEE-754 CPU (docs/reproducibility.md): the
discounts gamma^(dt / bin) come from one table per (gamma, bin, bins) computed in decimal software
arithmetic and snapped to a 2^-30 grid, values are snapped to a 2^-20 grid after each update,
and the advantages are snapped to that grid (integers in grid units) before the matching; the
rest is +, -, * and /, which IEEE-754 rounds identically everywhere.
"""

from __future__ import annotations

import decimal
import functools
import time
from collections import defaultdict
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from modevolve.atomic import atomic_open
from modevolve.baselines.cache import (
    artifact_path,
    as_city,
    cache_dir_of,
    cache_path,
    cache_root,
    check_city,
    city_fingerprint,
    load_or_train_model,
    read_meta,
    tail_mean,
    training_versions,
    write_meta,
)
from modevolve.cities import City
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.errors import DataError
from modevolve.registry import PlannerRequest
from modevolve.scenarios import SUITE, make_scenario
from modevolve.sim import PassengerRecord, Plan, PlanningState, SimResult, simulate

__all__ = [
    "TRAINING_VERSION",
    "TRAIN_SEED_MAX",
    "TRAIN_SEED_MIN",
    "FullRLPlanner",
    "FullRLSettings",
    "Transition",
    "ValueTable",
    "advantages",
    "cache_root",
    "discounts",
    "snap",
    "td_update",
    "train_full_rl",
    "transitions_of",
]

TRAIN_SEED_MIN = 10_000
TRAIN_SEED_MAX = 2**31 - 1
TERMINAL = -1  # time bin of the terminal state
#: Bumped whenever training changes what it learns (tests/baselines/test_training_version.py
#: holds a hash of this module's code): cached tables of another version are retrained.
TRAINING_VERSION = 2
#: Values and advantages are multiples of VALUE_GRID; discounts multiples of DISCOUNT_GRID.
VALUE_GRID_BITS = 20
DISCOUNT_GRID_BITS = 30
#: Full RL's training depends on these libraries besides Python (scipy: the matching).
LIBRARIES = ("numpy", "scipy")


def snap(x: float) -> float:
    """`x` rounded to the nearest multiple of 2^-VALUE_GRID_BITS (exact: scaling by a power of
    two and rounding to an integer lose nothing else)."""
    return float(round(x * 2**VALUE_GRID_BITS) / 2**VALUE_GRID_BITS)


@functools.cache
def discounts(gamma: float, bin_s: int, n_bins: int) -> np.ndarray:
    """gamma^(dt / bin_s) for dt = 0 .. n_bins * bin_s seconds, computed in decimal arithmetic
    (software, so the same everywhere) and rounded to a 2^-DISCOUNT_GRID_BITS grid. A longer
    dt only ever ends in the terminal state, whose value is 0."""
    ctx = decimal.Context(prec=40)
    log_g = ctx.ln(decimal.Decimal(gamma))
    scale = decimal.Decimal(2**DISCOUNT_GRID_BITS)
    out = np.array(
        [
            int(ctx.multiply(ctx.exp(ctx.divide(log_g * dt, bin_s)), scale).to_integral_value())
            / 2**DISCOUNT_GRID_BITS
            for dt in range(n_bins * bin_s + 1)
        ]
    )
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class FullRLSettings:
    """Table shape, learning rule and training budget (`episodes` simulated scenarios).

    `gamma` is the discount per time bin, `alpha` the TD step size, rewards are waits in units of
    `wait_scale_s` seconds, `explore_sd` the noise (reward units) on training advantages, `shapes`
    the (P, C, T) scenario shapes training draws from (default: the paper's nine).
    """

    bin_s: int = 300
    n_bins: int = 8
    gamma: float = 0.9
    alpha: float = 0.1
    episodes: int = 200
    wait_scale_s: float = 60.0
    explore_sd: float = 0.5
    shapes: tuple[tuple[int, int, int], ...] = tuple(SUITE.values())

    def __post_init__(self) -> None:
        checks = (
            ("bin_s", self.bin_s > 0, "> 0"),
            ("n_bins", self.n_bins > 0, "> 0"),
            ("gamma", 0 < self.gamma <= 1, "in (0, 1]"),
            ("alpha", 0 < self.alpha <= 1, "in (0, 1]"),
            ("episodes", self.episodes >= 0, ">= 0"),
            ("wait_scale_s", self.wait_scale_s > 0, "> 0"),
            ("explore_sd", self.explore_sd >= 0, ">= 0"),
            ("shapes", bool(self.shapes) and all(len(x) == 3 for x in self.shapes), "(P, C, T)s"),
        )
        for name, ok, want in checks:
            if not ok:
                raise ValueError(f"FullRLSettings.{name} must be {want}, got {getattr(self, name)}")
        object.__setattr__(self, "shapes", tuple(tuple(int(v) for v in x) for x in self.shapes))


@dataclass(frozen=True)
class Transition:
    """One taxi's move: state (zone index, time s) to (zone index, time s) with a reward; the
    duration is next_time - time."""

    zone: int
    time: int
    next_zone: int
    next_time: int | None  # None: the terminal state
    reward: float


@dataclass(frozen=True, eq=False)
class ValueTable:
    """V[zone index, time bin] of one city, with how it was trained."""

    values: np.ndarray
    city: str
    zone_ids: tuple[int, ...]
    settings: FullRLSettings
    seed: int | None = None
    fingerprint: str = ""
    train_s: float = 0.0
    meta: dict[str, object] = field(default_factory=dict)
    versions: dict[str, object] = field(default_factory=dict)

    @classmethod
    def zeros(cls, city: City, settings: FullRLSettings, seed: int | None = None) -> ValueTable:
        return cls(
            np.zeros((city.n_zones, settings.n_bins)),
            city.name,
            city.zone_ids,
            settings,
            seed,
            city_fingerprint(city),
            versions=training_versions(TRAINING_VERSION, LIBRARIES),
        )

    @property
    def discounts(self) -> np.ndarray:
        s = self.settings
        return discounts(s.gamma, s.bin_s, s.n_bins)

    def bin(self, t: int | np.ndarray) -> np.ndarray:
        """Time bin of time(s) t, TERMINAL at or after the last bin."""
        b = np.asarray(t, dtype=np.int64) // self.settings.bin_s
        return np.where(b < self.settings.n_bins, b, TERMINAL)

    def value(self, zone: np.ndarray | int, t: np.ndarray | int) -> np.ndarray:
        """V(zone index, bin(t)), 0 in the terminal state."""
        b = self.bin(t)
        v = self.values[np.asarray(zone), np.maximum(b, 0)]
        return np.where(b == TERMINAL, 0.0, v)

    def save(self, path: str | Path) -> Path:
        """Write `path` (.npz with the table) and `path` with suffix .json (metadata)."""
        path = artifact_path(path, ".npz")
        with atomic_open(path, binary=True) as fh:
            np.savez(fh, values=self.values, zone_ids=np.array(self.zone_ids))
        st = self.settings
        shape = {"bins": st.n_bins, "bin_s": st.bin_s, "gamma": st.gamma, "episodes": st.episodes}
        write_meta(path, "full-rl", self, fingerprint=self.fingerprint, **shape)
        return path

    @classmethod
    def load(cls, path: str | Path) -> ValueTable:
        path = Path(path).with_suffix(".npz")
        meta = read_meta(path, "value table or its .json metadata")
        raw = dict(meta["settings"])
        raw["shapes"] = tuple(tuple(x) for x in raw["shapes"])
        settings = FullRLSettings(**raw)
        with np.load(path) as data:
            values, zone_ids = data["values"], tuple(int(z) for z in data["zone_ids"])
        if values.shape != (len(zone_ids), settings.n_bins):
            raise DataError(f"{path}: table shape {values.shape} does not match its metadata")
        known = {"method", "city", "fingerprint", "bins", "bin_s", "gamma", "episodes", "seed"}
        own = known | {"settings", "train_s", "versions"}
        extra = {k: v for k, v in meta.items() if k not in own}
        return cls(
            values,
            meta["city"],
            zone_ids,
            settings,
            meta.get("seed"),
            meta.get("fingerprint", ""),
            float(meta.get("train_s", 0.0)),
            extra,
            dict(meta.get("versions") or {}),
        )


def td_update(table: ValueTable, transitions: list[Transition], alpha: float) -> None:
    """TD(0), in the given order: V(s) += alpha (R + gamma^(dt / bin) V(s') - V(s)), the new
    V(s) snapped to the value grid (`snap`)."""
    v, disc = table.values, table.discounts
    for tr in transitions:
        b = int(table.bin(tr.time))
        if b == TERMINAL:
            continue
        if tr.next_time is None or int(table.bin(tr.next_time)) == TERMINAL:
            target = tr.reward
        else:
            d = float(disc[tr.next_time - tr.time])
            target = tr.reward + d * float(table.value(tr.next_zone, tr.next_time))
        old = float(v[tr.zone, b])
        v[tr.zone, b] = snap(old + alpha * (target - old))


def transitions_of(result: SimResult, wait_scale_s: float) -> list[Transition]:
    """Each taxi's driven trajectory as transitions, latest first (ties by taxi id)."""
    sc = result.scenario
    idx, tt = sc.city.index, sc.city.tt
    by_v: dict[int, list[PassengerRecord]] = defaultdict(list)
    for rec in result.records:
        if rec.served:
            by_v[rec.vehicle].append(rec)
    out: list[tuple[int, int, Transition]] = []
    for veh in sc.vehicles:
        zone, free = idx[veh.start], veh.available
        for rec in sorted(by_v.get(veh.id, []), key=lambda x: x.pickup):
            o, d = idx[rec.origin], idx[rec.destination]
            dep = rec.pickup_arrival - int(tt[zone, o])
            if dep > free:
                out.append((free, veh.id, Transition(zone, free, zone, dep, 0.0)))
            reward = -rec.wait / wait_scale_s
            out.append((dep, veh.id, Transition(zone, dep, d, rec.dropoff, reward)))
            zone, free = d, rec.dropoff
        out.append((free, veh.id, Transition(zone, free, zone, None, 0.0)))
    out.sort(key=lambda x: (-x[0], x[1]))
    return [t for _, _, t in out]


def advantages(
    table: ValueTable,
    zone: np.ndarray,
    free: np.ndarray,
    p: AssignmentProblem,
    cols: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Advantage matrix (taxis x passengers `cols`) in units of the value grid (integers, so that
    the matching's sums are exact and its ties true ties) and the drop-off times it assumes."""
    s = table.settings
    o, d, r = p.origin[cols], p.destination[cols], p.request[cols]
    arrive = free[:, None] + p.tt[zone[:, None], o[None, :]]
    pick = np.maximum(arrive, r[None, :])
    drop = pick + p.tt[o, d][None, :]
    reward = -(pick - r[None, :]) / s.wait_scale_s
    dt = np.asarray(drop - free[:, None], dtype=np.int64)
    disc = table.discounts[np.clip(dt, 0, s.n_bins * s.bin_s)]  # longer: terminal, V(s') = 0
    nxt = table.value(np.broadcast_to(d[None, :], drop.shape), drop)
    cur = table.value(zone, free)[:, None]
    return np.rint((disc * nxt - cur + reward) * 2**VALUE_GRID_BITS), drop


def dispatch(
    table: ValueTable, p: AssignmentProblem, noise: tuple[float, np.random.Generator] | None
) -> tuple[list[list[int]], float]:
    """Rounds of max-advantage matchings until every passenger is routed; routes per taxi row.

    Advantages (with the exploration `noise`, snapped too) are integers in grid units; equal ones
    are true ties, which the matching breaks by position: taxis and passengers in id order."""
    zone, free = p.start.copy(), p.available.copy()
    left = np.arange(p.n_passengers)
    routes: list[list[int]] = [[] for _ in range(p.n_taxis)]
    total_adv = 0
    while left.size:
        adv, drop = advantages(table, zone, free, p, left)
        if noise is not None:
            sd, rng = noise
            adv = adv + np.rint(rng.normal(0.0, sd, adv.shape) * 2**VALUE_GRID_BITS)
        rows, cols = linear_sum_assignment(adv, maximize=True)
        total_adv += int(adv[rows, cols].sum())
        for v, c in zip(rows.tolist(), cols.tolist(), strict=True):
            j = int(left[c])
            routes[v].append(j)
            zone[v], free[v] = p.destination[j], drop[v, c]
        left = np.delete(left, cols)
    return routes, total_adv / 2**VALUE_GRID_BITS


class FullRLPlanner:
    """Dispatch by a learned value table (module docstring).

    With `table=None` the table is trained on first use for the city of the first state
    (`FullRLSettings`, `seed`), read from / written to `cache_dir` (default `cache_root()`,
    `None`: no cache) keyed by city, settings, seed and versions (`baselines.cache`).
    """

    name = "full-rl"

    def __init__(
        self,
        table: ValueTable | None = None,
        *,
        settings: FullRLSettings | None = None,
        seed: int = 0,
        cache_dir: str | Path | None = "default",
        noise: tuple[float, np.random.Generator] | None = None,
    ) -> None:
        self.table = table
        self.settings = table.settings if table is not None else settings or FullRLSettings()
        self.seed = seed
        self.cache_dir = cache_dir_of(cache_dir, "full_rl")
        self.noise = noise

    @classmethod
    def load(cls, path: str | Path) -> FullRLPlanner:
        return cls(ValueTable.load(path))

    def table_for(self, city: City) -> ValueTable:
        if self.table is not None:
            check_city("value table", self.table.city, self.table.zone_ids, city)
            return self.table
        self.table = load_or_train(city, self.settings, self.seed, self.cache_dir)
        return self.table

    def plan(self, state: PlanningState) -> Plan:
        t0 = time.perf_counter()
        table = self.table_for(state.city)
        p = AssignmentProblem.from_state(state)
        routes, adv = dispatch(table, p, self.noise)
        out = {
            int(p.taxi_ids[v]): tuple(int(p.passenger_ids[j]) for j in rt)
            for v, rt in enumerate(routes)
            if rt
        }
        return Plan(out, {"advantage": adv, "full_rl_s": time.perf_counter() - t0})


def train_full_rl(
    city: City | str,
    settings: FullRLSettings,
    rng: np.random.Generator,
    *,
    seed: int | None = None,
) -> ValueTable:
    """Learn V by TD(0) on `settings.episodes` simulated scenarios (module docstring); `seed`
    (the one `rng` came from) is only recorded in the metadata."""
    city = as_city(city)
    t0 = time.perf_counter()
    table = ValueTable.zeros(city, settings)
    waits = []
    for _ in range(settings.episodes):
        shape = settings.shapes[int(rng.integers(len(settings.shapes)))]
        episode_seed = int(rng.integers(TRAIN_SEED_MIN, TRAIN_SEED_MAX))
        sc = make_scenario(city, *shape, seed=episode_seed)
        noise = (settings.explore_sd, rng) if settings.explore_sd > 0 else None
        res = simulate(sc, FullRLPlanner(table, noise=noise, cache_dir=None))
        waits.append(res.mean_wait_min)
        td_update(table, transitions_of(res, settings.wait_scale_s), settings.alpha)
    meta: dict[str, object] = {"train_mean_wait_min_last20pct": tail_mean(waits)}
    train_s = time.perf_counter() - t0
    return ValueTable(
        table.values,
        city.name,
        city.zone_ids,
        settings,
        seed,
        table.fingerprint,
        train_s,
        meta,
        table.versions,
    )


def load_or_train(
    city: City, settings: FullRLSettings, seed: int, cache_dir: str | Path | None
) -> ValueTable:
    """The cached table for (city, settings, seed), trained (and cached) when missing."""
    versions = training_versions(TRAINING_VERSION, LIBRARIES)
    path = cache_path(city, settings, seed, cache_dir, ".npz", versions)
    train = partial(train_full_rl, city, settings, np.random.default_rng(seed), seed=seed)
    return load_or_train_model(path, ValueTable.load, train, versions)


def full_rl_planner(request: PlannerRequest) -> FullRLPlanner:
    """Factory of the `full-rl` method: the saved table `request.model`, else trained."""
    if request.model:
        return FullRLPlanner.load(request.model)
    return FullRLPlanner(seed=request.seed)
