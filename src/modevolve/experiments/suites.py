"""Suites: named, versioned descriptions of runs (methods x cities x scenarios x seeds x runs).

A suite expands to a deterministic tuple of `RunSpec`. A run's `run_id` is a hash of its content
(method, city, scenario, scenario seed, repetition, semantics, search budget, proposer, and the
run it depends on), never of the suite that names it: two suites that need the same run share one
result in a bench directory. `quick=True` gives each suite a reduced budget (documented per suite
in `Suite.quick_note`) that finishes in minutes on a laptop.

What a suite needs to know of a method is in its registry entry (`modevolve.registry.Method`):
the search methods (FunSearch, EoH, ours: a `budget`) take a search budget and are repeated 3
times as in the paper (repetition `run` is the search seed), and so is a `seeded` method (Full
RL: `run` r is its training seed, `simulate --method full-rl --seed r`); the other methods run
once.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, fields, replace
from typing import Any

from modevolve.errors import ModevolveError
from modevolve.instance_sets import VALIDATE_TOP
from modevolve.prompts import COMPOSITIONS, DEFAULT_COMPOSITION
from modevolve.proposers.factory import PROPOSERS
from modevolve.registry import REPOSITIONS, method_info
from modevolve.scenarios import SUITE
from modevolve.sim import Semantics

#: Bumped when the meaning of a run's fields changes (it is part of every run id).
SPEC_VERSION = 1
CITIES = ("nyc", "chicago")
_SCENARIO = re.compile(r"^(S[1-9]|P\d+_C\d+_T\d+)$")
#: A repositioning run's table row is `<method>+reposition-<policy>` (the method name of its
#: `simulate --json` summary); its label names the policy.
REPOSITION_ROW = "+reposition-"
REPOSITION_LABELS = {"lp": "rebalancing LP", "lookahead": "look-ahead LP"}


def row_label(row: str) -> str:
    """The label of a table row: the method's, and `+ <policy>` for a repositioning row."""
    method, _, policy = row.partition(REPOSITION_ROW)
    label = method_info(method).label
    return f"{label} + {REPOSITION_LABELS.get(policy, policy)}" if policy else label


@dataclass(frozen=True, slots=True)
class SearchBudget:
    """The search of an LLM method: harmony search settings for ours, the sample budget
    (population x iterations) for FunSearch / EoH."""

    population: int = 5
    iterations: int = 10
    hmcr: float = 0.9
    par: float = 0.5
    temperature: float = 0.9
    composition: str = DEFAULT_COMPOSITION
    loop: str = "closed"

    def __post_init__(self) -> None:
        if self.population < 1 or self.iterations < 0:
            raise ModevolveError(f"search budget: bad population/iterations in {self}")
        if self.composition not in COMPOSITIONS:
            raise ModevolveError(f"search budget: unknown composition {self.composition!r}")
        if self.loop not in ("closed", "open"):
            raise ModevolveError(f"search budget: loop must be closed or open, not {self.loop!r}")

    @property
    def evaluations(self) -> int:
        return self.population * (self.iterations + 1)


#: The paper's search settings (Sec. 4.1: EoH and ours 10 iterations x population 5); each
#: method's population x iterations is its `Method.budget` (FunSearch 1 x 20 samples, the `best`
#: preset 10 x 40).
PAPER_SEARCH = SearchBudget()
#: `--quick`: population 3 x 2 iterations (9 evaluations) for every LLM method.
QUICK_SEARCH = SearchBudget(population=3, iterations=2)


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One run: a method on one scenario of one city, with its repetition and search budget.

    `scenario` is S1..S9 (the paper's instance of the city) or a shape `P.._C.._T..` generated
    with `scenario_seed`. `source` (method ``transfer``) is the run whose best objective is
    replayed here. `sets` (train, validate, test scenario seeds of `scenario`'s shape) and
    `budget` make a search run on instance sets (`modevolve.experiments.heldout_runs`);
    `reposition` (a policy of `registry.REPOSITIONS` other than `none`) composes a method that
    plans step by step with that repositioning policy (`simulate --reposition`); absent, these
    are not part of the identity (the run ids of other suites are unchanged). `tags` label
    the run's place in a suite's tables; they are not part of the run's identity.
    """

    method: str
    city: str
    scenario: str
    scenario_seed: int | None = None
    run: int = 0
    semantics: Semantics = "paper"
    search: SearchBudget | None = None
    proposer: str | None = None
    source: RunSpec | None = None
    sets: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]] | None = None
    budget: int | None = None
    reposition: str | None = None
    tags: tuple[tuple[str, str], ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if not _SCENARIO.match(self.scenario):
            raise ModevolveError(f"run spec: scenario must be S1..S9 or P.._C.._T.., got {self}")
        if self.scenario.startswith("S") and self.scenario_seed is not None:
            raise ModevolveError(f"run spec: {self.scenario} is a fixed instance; drop the seed")
        if self.semantics not in ("paper", "online"):
            raise ModevolveError(f"run spec: semantics must be paper or online, got {self}")
        if method_info(self.method).needs_source and self.source is None:
            raise ModevolveError(f"run spec: method {self.method} needs a source run")
        if self.proposer is not None and self.proposer not in PROPOSERS.searching():
            raise ModevolveError(f"run spec: proposer must be one of {PROPOSERS.searching()}")
        if self.reposition is not None and (
            self.reposition not in REPOSITIONS or self.reposition == "none" or self.sets
        ):
            raise ModevolveError(
                f"run spec: reposition must be one of {', '.join(REPOSITIONS)} but none, on a "
                f"run without instance sets, got {self}"
            )

    @property
    def row(self) -> str:
        """The run's row in a table: its method, or `<method>+reposition-<policy>`."""
        if self.reposition is None:
            return self.method
        return f"{self.method}{REPOSITION_ROW}{self.reposition}"

    def identity(self) -> dict[str, Any]:
        """What the run id hashes: every field but the tags (a source by its own run id)."""
        out: dict[str, Any] = {"spec_version": SPEC_VERSION}
        for f in fields(self):
            if f.name == "tags":
                continue
            value = getattr(self, f.name)
            if f.name in ("sets", "budget", "reposition"):
                if value is not None:
                    out[f.name] = [list(v) for v in value] if f.name == "sets" else value
                continue
            if f.name == "source":
                value = value.run_id if value is not None else None
            elif f.name == "search":
                value = _budget_dict(value)
            out[f.name] = value
        return out

    @property
    def run_id(self) -> str:
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        digest = hashlib.sha256(text.encode()).hexdigest()[:12]
        seed = f"-s{self.scenario_seed}" if self.scenario_seed is not None else ""
        return f"{self.row}_{self.city}_{self.scenario}{seed}_r{self.run}_{digest}"

    @property
    def depends_on(self) -> tuple[str, ...]:
        return (self.source.run_id,) if self.source is not None else ()

    @property
    def scenario_key(self) -> tuple[str, str, int | None, str]:
        """What identifies the scenario a run is played on (for pairing with a reference)."""
        return (self.city, self.scenario, self.scenario_seed, self.semantics)

    @property
    def scenario_label(self) -> str:
        if self.scenario in SUITE:
            p, c, t = SUITE[self.scenario]
            return f"{self.scenario} P{p}_C{c}_T{t}"
        seed = f" seed {self.scenario_seed}" if self.scenario_seed is not None else ""
        return self.scenario + seed

    def tag(self, key: str, default: str = "") -> str:
        return dict(self.tags).get(key, default)

    def with_tags(self, **tags: str) -> RunSpec:
        return replace(self, tags=tuple(sorted({**dict(self.tags), **tags}.items())))

    @property
    def cost(self) -> float:
        """A rough relative cost (for the progress bar's ETA): passengers x steps x evaluations."""
        p, _, t = shape_of(self.scenario)
        evals = self.search.evaluations if self.search is not None else 1
        if self.sets is not None and self.budget is not None:
            evals = self.budget + VALIDATE_TOP * len(self.sets[1]) + len(self.sets[2])
        factor = method_info(self.method).cost
        return max(1.0, p * (t / 300 + 1) * evals * factor / 100)

    def to_dict(self) -> dict[str, Any]:
        return {
            **{k: v for k, v in self.identity().items() if k != "spec_version"},
            "source": self.source.to_dict() if self.source is not None else None,
            "tags": dict(self.tags),
            "run_id": self.run_id,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunSpec:
        search = data.get("search")
        source = data.get("source")
        return cls(
            method=data["method"],
            city=data["city"],
            scenario=data["scenario"],
            scenario_seed=data.get("scenario_seed"),
            run=int(data.get("run", 0)),
            semantics=data.get("semantics", "paper"),
            search=SearchBudget(**search) if search else None,
            proposer=data.get("proposer"),
            source=cls.from_dict(source) if source else None,
            sets=tuple(tuple(int(x) for x in v) for v in data["sets"])  # type: ignore[arg-type]
            if data.get("sets")
            else None,
            budget=data.get("budget"),
            reposition=data.get("reposition"),
            tags=tuple(sorted((data.get("tags") or {}).items())),
        )


def _budget_dict(b: SearchBudget | None) -> dict[str, Any] | None:
    return None if b is None else {f.name: getattr(b, f.name) for f in fields(b)}


def shape_of(scenario: str) -> tuple[int, int, int]:
    """(P, C, T) of S1..S9 or of a `P.._C.._T..` name."""
    if scenario in SUITE:
        return SUITE[scenario]
    p, c, t = (int(x) for x in re.findall(r"\d+", scenario))
    return p, c, t


@dataclass(frozen=True)
class Suite:
    """A named, versioned set of runs; `kind` tells the report how to render it."""

    name: str
    version: int
    kind: str
    title: str
    description: str
    quick_note: str
    build: Callable[[bool, str], list[RunSpec]] = field(repr=False)

    def runs(self, quick: bool = False, proposer: str = "offline") -> tuple[RunSpec, ...]:
        """The runs in a deterministic order; a run named twice (other tags) is listed twice."""
        kinds = PROPOSERS.searching()
        if proposer not in kinds:
            raise ModevolveError(f"proposer must be one of {kinds}, got {proposer!r}")
        return tuple(self.build(quick, proposer))

    def manifest_name(self, quick: bool) -> str:
        return f"{self.name}-quick" if quick else self.name


# ---------------------------------------------------------------------------------------------
# Builders


def _spec(
    method: str,
    city: str,
    scenario: str,
    *,
    run: int = 0,
    seed: int | None = None,
    search: SearchBudget | None = None,
    proposer: str = "offline",
    source: RunSpec | None = None,
    **tags: str,
) -> RunSpec:
    uses_search = method_info(method).searches
    return RunSpec(
        method=method,
        city=city,
        scenario=scenario,
        scenario_seed=seed,
        run=run,
        search=search if uses_search else None,
        proposer=proposer if uses_search else None,
        source=source,
        tags=tuple(sorted(tags.items())),
    )


#: The rows of Tables 1 and 2 (the paper's methods) and the extra methods of this package.
PAPER_TABLE_METHODS = (
    "distance",
    "distance-utilization",
    "temporal-utilization",
    "default",
    "rl-seq",
    "full-rl",
    "funsearch",
    "eoh",
    "ours",
)
#: `ours-best` is the `best` preset (`modevolve.dispatch.presets`), beside the paper's `ours`.
EXTRA_TABLE_METHODS = ("ours-best", "greedy", "insertion", "first-job-wait", "clairvoyant")
TABLE_METHODS = PAPER_TABLE_METHODS + EXTRA_TABLE_METHODS
#: The method every paired difference of a report is taken against (the paper's default
#: objective; a suite with such differences runs it too).
DIFF_REFERENCE = "default"
#: A table repeats each search method and each seeded method (Full RL: training seeds 0, 1, 2).
PAPER_RUNS = 3
QUICK_TABLE_SCENARIOS = ("S1", "S5", "S9")
#: The ablation scenarios of Table 3 / the error-rate table. P100_C80_T900 and P130_C80_T1200
#: are the shapes of S5 and S8 (the paper's numbers for them equal Table 1's "Ours" on S5 / S8),
#: so the suite uses those instances; the two smaller shapes are generated with seed 0.
ABLATION_SCENARIOS = ("P50_C30_T300", "P70_C60_T600", "S5", "S8")
HEATMAP_METHODS = ("default", "rl-seq", "full-rl", "funsearch", "eoh", "ours")


def _search_for(method: str, quick: bool) -> SearchBudget | None:
    """The method's search budget in a suite (`Method.budget`; `--quick`: QUICK_SEARCH)."""
    budget = method_info(method).budget
    if budget is None:
        return None
    if quick:
        return QUICK_SEARCH
    return replace(PAPER_SEARCH, population=budget.population, iterations=budget.iterations)


def _gen_seed(scenario: str) -> int | None:
    return None if scenario in SUITE else 0


def _table(city: str) -> Callable[[bool, str], list[RunSpec]]:
    def build(quick: bool, proposer: str) -> list[RunSpec]:
        scenarios = QUICK_TABLE_SCENARIOS if quick else tuple(SUITE)
        out = []
        for method in TABLE_METHODS:
            repeated = method_info(method).repeats
            runs = (1 if quick else PAPER_RUNS) if repeated else 1
            for sc in scenarios:
                for r in range(runs):
                    s = _search_for(method, quick)
                    out.append(_spec(method, city, sc, run=r, search=s, proposer=proposer))
        return out

    return build


def _ours_nyc(
    quick: bool, proposer: str, points: Iterable[tuple[str, dict[str, Any]]]
) -> list[RunSpec]:
    """`ours` on NYC at each (scenario, search changes) point, `runs` times; each change is also
    a tag (its value as text)."""
    runs = 1 if quick else PAPER_RUNS
    base = QUICK_SEARCH if quick else PAPER_SEARCH
    return [
        _spec(
            "ours",
            "nyc",
            sc,
            run=r,
            seed=_gen_seed(sc),
            search=replace(base, **changes),
            proposer=proposer,
            source=None,
            **{k: str(v) for k, v in changes.items()},
        )
        for sc, changes in points
        for r in range(runs)
    ]


def _composition(quick: bool, proposer: str) -> list[RunSpec]:
    scenarios = ABLATION_SCENARIOS[:2] if quick else ABLATION_SCENARIOS
    points = [(sc, {"composition": comp}) for comp in COMPOSITIONS for sc in scenarios]
    return _ours_nyc(quick, proposer, points)


def _query(quick: bool, proposer: str) -> list[RunSpec]:
    sc = "S4" if quick else "S8"
    return _ours_nyc(quick, proposer, [(sc, {"loop": loop}) for loop in ("open", "closed")])


HMCR_VALUES = (0.1, 0.5, 0.9)
PAR_VALUES = (0.2, 0.5, 0.8)
TEMPERATURES = (0.1, 0.5, 0.9, 1.3)


def _grid(quick: bool, proposer: str) -> list[RunSpec]:
    sc = "P50_C30_T300" if quick else "S5"
    points = [(sc, {"hmcr": h, "par": p}) for h in HMCR_VALUES for p in PAR_VALUES]
    return _ours_nyc(quick, proposer, points)


def _temperature(quick: bool, proposer: str) -> list[RunSpec]:
    scenarios = ("P50_C30_T300",) if quick else ("P50_C30_T300", "P70_C60_T600", "S5")
    points = [(sc, {"temperature": t}) for sc in scenarios for t in TEMPERATURES]
    return _ours_nyc(quick, proposer, points)


def _heatmaps(quick: bool, proposer: str) -> list[RunSpec]:
    return [
        _spec(m, city, "S9", search=_search_for(m, quick), proposer=proposer)
        for city in CITIES
        for m in HEATMAP_METHODS
    ]


SEEDS_METHODS = ("default", "greedy", "insertion", "first-job-wait", "ours")
SEEDS = (0, 1, 2, 3, 4)


def _seeds(quick: bool, proposer: str) -> list[RunSpec]:
    cities = ("nyc",) if quick else CITIES
    keys = ("S1", "S4") if quick else tuple(SUITE)
    seeds = SEEDS[:2] if quick else SEEDS
    methods = ("default", "greedy", "ours") if quick else SEEDS_METHODS
    out = []
    for city in cities:
        for key in keys:
            p, c, t = SUITE[key]
            shape = f"P{p}_C{c}_T{t}"
            for seed in seeds:
                for m in methods:
                    s = _search_for(m, quick)
                    out.append(_spec(m, city, shape, seed=seed, search=s, proposer=proposer))
    return out


TransferTarget = tuple[str, str, str, int | None]


def _targets(
    city: str,
    other: str,
    shape: str,
    seeds: tuple[int, ...],
    sizes: tuple[str, ...],
    others: tuple[str, ...],
) -> tuple[TransferTarget, ...]:
    """The shape of the training scenario at held-out `seeds`, other `sizes` of `city`, and
    scenarios of the `other` city."""
    return (
        *(("held-out seed", city, shape, seed) for seed in seeds),
        *(("held-out size", city, sc, None) for sc in sizes),
        *(("other city", other, sc, None) for sc in others),
    )


#: Transfer: (train city, train scenario) -> held-out targets (group, city, scenario, seed).
TRANSFER_FULL = {
    (city, "S5"): _targets(
        city, other, "P100_C80_T900", (1, 2, 3), ("S2", "S8", "S9"), ("S5", "S9")
    )
    for city, other in (("nyc", "chicago"), ("chicago", "nyc"))
}
TRANSFER_QUICK = {
    ("nyc", "S1"): _targets("nyc", "chicago", "P35_C60_T600", (1, 2), ("S4",), ("S1",)),
}


def _transfer(quick: bool, proposer: str) -> list[RunSpec]:
    plan = TRANSFER_QUICK if quick else TRANSFER_FULL
    runs = 1 if quick else PAPER_RUNS
    search = QUICK_SEARCH if quick else PAPER_SEARCH
    out = []
    for (city, sc), targets in plan.items():
        train = f"{city} {sc}"
        sources = [
            _spec(
                "ours", city, sc, run=r, search=search, proposer=proposer, role="train", train=train
            )
            for r in range(runs)
        ]
        out += sources
        for group, tcity, tsc, seed in targets:
            out.append(
                _spec("default", tcity, tsc, seed=seed, role="reference", group=group, train=train)
            )
            out += [
                replace(
                    _spec(
                        "transfer",
                        tcity,
                        tsc,
                        seed=seed,
                        source=src,
                        role="transfer",
                        group=group,
                        train=train,
                    ),
                    run=src.run,
                )
                for src in sources
            ]
    return out


#: The held-out suite's methods: searches run on instance sets (3 runs, run r = `--seed r`),
#: seeded methods once per training seed on each test instance, the rest once per instance.
HELDOUT_SEARCHES = ("ours", "ours-best", "funsearch", "eoh")
HELDOUT_SEEDED = ("full-rl", "rl-seq")
HELDOUT_FIXED = ("insertion", "greedy", "first-job-wait", "default", "clairvoyant")
#: The repositioning baselines (issue 24), as rows `<method>+reposition-<policy>`: once per
#: test instance, as `simulate --method M --reposition P`; Ours (best) + LP: each search run's
#: policy with the LP on each test instance.
HELDOUT_REPOSITIONED = (
    f"first-job-wait{REPOSITION_ROW}lp",
    f"first-job-wait{REPOSITION_ROW}lookahead",
    f"insertion{REPOSITION_ROW}lp",
    f"ours-best{REPOSITION_ROW}lp",
)


@dataclass(frozen=True)
class HeldoutConfig:
    """The size of a held-out suite: its cells (cities x shapes x semantics), the scenario seeds
    of the training, validation and test sets (of each cell's shape), the budget (simulations of
    one training instance, the same for every search) and the runs per search or seeded method.
    `methods` are table rows: a method, or a repositioning baseline `<method>+reposition-<policy>`.
    Every method of a cell is scored on the same test instances."""

    cities: tuple[str, ...] = CITIES
    shapes: tuple[str, ...] = ("S2", "S6", "S9")
    semantics: tuple[Semantics, ...] = ("paper", "online")
    train: tuple[int, ...] = (0, 1, 2, 3, 4)
    validate: tuple[int, ...] = (5, 6, 7, 8, 9)
    test: tuple[int, ...] = tuple(range(10, 30))
    budget: int = 55
    runs: int = PAPER_RUNS
    methods: tuple[str, ...] = (
        HELDOUT_SEARCHES + HELDOUT_SEEDED + HELDOUT_FIXED + HELDOUT_REPOSITIONED
    )

    def __post_init__(self) -> None:
        if set(self.test) & (set(self.train) | set(self.validate)):
            raise ModevolveError("held-out suite: the test seeds must not be searched on")
        if not self.test or not self.train or self.budget < len(self.train):
            raise ModevolveError(f"held-out suite: bad sets or budget in {self}")
        for row in self.methods:
            method, _, policy = row.partition(REPOSITION_ROW)
            info = method_info(method)
            if policy and info.searches and "preset" not in info.options:
                raise ModevolveError(f"held-out suite: {row}: only the hybrid's policy applies")


#: `modevolve bench heldout`: issue 22's table (20 test instances, budget 55 = EoH's paper
#: budget, both cities, S2 / S6 / S9, both semantics).
HELDOUT_FULL = HeldoutConfig()
#: `--quick`: NYC and Chicago S2, online semantics, 10 test instances, budget 55, without RL-Seq
#: (it needs PyTorch, the `rl` extra, and its training does not fit a quick budget).
HELDOUT_QUICK = HeldoutConfig(
    shapes=("S2",),
    semantics=("online",),
    test=tuple(range(10, 20)),
    methods=(*HELDOUT_SEARCHES, "full-rl", *HELDOUT_FIXED, *HELDOUT_REPOSITIONED),
)


def heldout_runs(cfg: HeldoutConfig, proposer: str = "offline") -> list[RunSpec]:
    """The runs of a held-out suite of size `cfg`. A search run is `scenario` = the cell's shape
    with `sets` and `budget` (its test waits are per instance); any other method runs once per
    test instance (`scenario` = the shape's P.._C.._T.. name with that scenario seed, tag
    `cell` = the shape), and so does each repositioning baseline (`reposition` = its policy);
    a repositioned hybrid (`ours-best+reposition-lp`) is its search run r's policy (`source`)
    applied with the policy on each test instance, run r."""
    sets = (cfg.train, cfg.validate, cfg.test)
    out: list[RunSpec] = []
    for semantics in cfg.semantics:
        for city in cfg.cities:
            for shape in cfg.shapes:
                p, c, t = shape_of(shape)
                name = f"P{p}_C{c}_T{t}"
                for row in cfg.methods:
                    method, _, policy = row.partition(REPOSITION_ROW)
                    info = method_info(method)
                    searches = [
                        RunSpec(
                            method,
                            city,
                            shape,
                            run=r,
                            semantics=semantics,
                            proposer=proposer,
                            sets=sets,
                            budget=cfg.budget,
                            tags=(("cell", shape),),
                        )
                        for r in range(cfg.runs)
                    ]
                    if info.searches and not policy:
                        out += searches
                        continue
                    runs = cfg.runs if info.repeats or info.searches else 1
                    out += [
                        RunSpec(
                            method,
                            city,
                            name,
                            scenario_seed=seed,
                            run=r,
                            semantics=semantics,
                            source=searches[r] if info.searches else None,
                            reposition=policy or None,
                            tags=(("cell", shape),),
                        )
                        for seed in cfg.test
                        for r in range(runs)
                    ]
    return out


def _heldout(quick: bool, proposer: str) -> list[RunSpec]:
    return heldout_runs(HELDOUT_QUICK if quick else HELDOUT_FULL, proposer)


#: `modevolve bench heldout-8x`: the held-out suite with every search at 8x the paper's budget.
HELDOUT_BUDGET_FACTOR = 8


def heldout_at(budget: int, name: str | None = None) -> Suite:
    """The `heldout` suite with every search at `budget` simulations of one training instance
    (`bench heldout --budget N`: suite `heldout-b<N>`; `heldout-8x`: budget 440). Its other runs
    are heldout's own (the same run ids), so one bench directory holds several budgets; its
    report sets them beside the paper budget's runs (`report_budgets`)."""

    def build(quick: bool, proposer: str) -> list[RunSpec]:
        cfg = HELDOUT_QUICK if quick else HELDOUT_FULL
        return heldout_runs(replace(cfg, budget=budget), proposer)

    factor = f" ({budget / HELDOUT_FULL.budget:g}x the paper's {HELDOUT_FULL.budget})"
    return Suite(
        name or f"heldout-b{budget}",
        1,
        "heldout-budgets",
        f"Held-out test instances at budget {budget}" + factor,
        f"The heldout suite with every search at budget {budget}{factor} simulations of one "
        "training instance (the other runs are heldout's own); its report sets each search "
        f"method's budget-{HELDOUT_FULL.budget} runs, where the bench directory has them, "
        "beside these.",
        f"NYC and Chicago S2, online semantics, test seeds 10-19, budget {budget}; no RL-Seq.",
        build,
    )


SUITES: dict[str, Suite] = {
    s.name: s
    for s in (
        Suite(
            "table1",
            1,
            "table",
            "Table 1: mean passenger wait (min), New York",
            "All methods of the paper's Table 1 plus Ours (best), greedy, insertion, "
            "first-job-wait and the clairvoyant reference on S1..S9 of NYC; LLM methods and "
            "Full RL (training seeds 0, 1, 2) 3 runs each.",
            "S1, S5, S9; LLM methods 1 run with population 3 x 2 iterations.",
            _table("nyc"),
        ),
        Suite(
            "table2",
            1,
            "table",
            "Table 2: mean passenger wait (min), Chicago",
            "As table1 on Chicago.",
            "S1, S5, S9; LLM methods 1 run with population 3 x 2 iterations.",
            _table("chicago"),
        ),
        Suite(
            "prompt-composition",
            1,
            "composition",
            "Table 3 and the error-rate table: prompt composition",
            "Ours with the 3 prompt compositions on P50_C30_T300, P70_C60_T600, P100_C80_T900 "
            "(S5) and P130_C80_T1200 (S8) of NYC, 3 runs each.",
            "P50_C30_T300 and P70_C60_T600; 1 run with population 3 x 2 iterations.",
            _composition,
        ),
        Suite(
            "query-mechanism",
            1,
            "query",
            "Table 4: open-loop vs closed-loop queries",
            "Ours with a single open-loop query vs a query per step on P130_C80_T1200 (S8), "
            "3 runs; queries and tokens per iteration.",
            "S4 (P50_C60_T900, 3 decision steps); 1 run with population 3 x 2 iterations.",
            _query,
        ),
        Suite(
            "hmcr-par",
            1,
            "grid",
            "HMCR x PAR grid",
            "Ours with HMCR in {0.1, 0.5, 0.9} x PAR in {0.2, 0.5, 0.8} on P100_C80_T900 (S5), "
            "3 runs each.",
            "P50_C30_T300; 1 run with population 3 x 2 iterations.",
            _grid,
        ),
        Suite(
            "temperature",
            1,
            "temperature",
            "LLM temperature landscape",
            "Ours at temperature 0.1, 0.5, 0.9, 1.3 on P50_C30_T300, P70_C60_T600, "
            "P100_C80_T900 (S5), 3 runs each.",
            "P50_C30_T300; 1 run with population 3 x 2 iterations.",
            _temperature,
        ),
        Suite(
            "heatmaps",
            1,
            "heatmap",
            "Spatiotemporal wait heat maps on S9",
            "Default, RL-Seq, Full RL, FunSearch, EoH and ours on S9 of both cities (run 0): "
            "mean wait per zone and pickup-time slot (600 s NYC, 800 s Chicago).",
            "LLM methods with population 3 x 2 iterations.",
            _heatmaps,
        ),
        Suite(
            "seeds",
            1,
            "seeds",
            "Across generated scenario seeds",
            "Default, greedy, insertion, first-job-wait and ours on every (P, C, T) of S1..S9 "
            "generated with seeds 0..4, both cities.",
            "NYC, shapes of S1 and S4, seeds 0 and 1; default, greedy and ours (3 x 2).",
            _seeds,
        ),
        Suite(
            "transfer",
            1,
            "transfer",
            "Transfer of an evolved objective",
            "Ours evolved on S5 of each city (3 runs); the best objective replayed on held-out "
            "seeds and sizes of the same city and on the other city, against the default.",
            "Evolve on NYC S1 (1 run, 3 x 2); targets 2 seeds, S4, Chicago S1.",
            _transfer,
        ),
        Suite(
            "heldout",
            2,
            "heldout",
            "Held-out test instances at equal budgets",
            "Every method on the same 20 test instances (scenario seeds 10-29) of S2, S6 and S9 "
            "of both cities, paper and online semantics; Ours (paper), Ours (best), FunSearch "
            "and EoH search on training seeds 0-4, select on validation seeds 5-9, budget 55 "
            "simulations of one training instance, 3 runs each (run r = --seed r); Full RL with "
            "training seeds 0, 1, 2; RL-Seq once; first-job-wait with the rebalancing LP and the "
            "look-ahead LP, insertion and Ours (best)'s policies with the LP "
            "(simulate --reposition).",
            "NYC and Chicago S2, online semantics, test seeds 10-19, budget 55; no RL-Seq.",
            _heldout,
        ),
        heldout_at(HELDOUT_FULL.budget * HELDOUT_BUDGET_FACTOR, "heldout-8x"),
    )
}


def get_suite(name: str) -> Suite:
    try:
        return SUITES[name]
    except KeyError:
        raise ModevolveError(f"unknown suite {name!r}; choose one of {', '.join(SUITES)}") from None


def unique_runs(specs: tuple[RunSpec, ...] | list[RunSpec]) -> list[RunSpec]:
    """The runs to execute: each run id once, in first-seen order."""
    seen: dict[str, RunSpec] = {}
    for s in specs:
        seen.setdefault(s.run_id, s)
    return list(seen.values())


@dataclass(frozen=True, slots=True)
class RunFilter:
    """The runs of a suite that `modevolve bench SUITE --method M --scenario S --city C` selects:
    a run matches when its method (its table row: `first-job-wait+reposition-lp` names a
    repositioning baseline), scenario (S1..S9 or a shape; every scenario seed of a shape) and
    city are among those given (an empty set: any)."""

    methods: frozenset[str] = frozenset()
    scenarios: frozenset[str] = frozenset()
    cities: frozenset[str] = frozenset()

    @classmethod
    def of(
        cls,
        methods: Iterable[str] = (),
        scenarios: Iterable[str] = (),
        cities: Iterable[str] = (),
    ) -> RunFilter:
        """A filter of the values given (scenario names upper-cased, cities lower-cased)."""
        return cls(
            frozenset(methods),
            frozenset(s.upper() for s in scenarios),
            frozenset(c.lower() for c in cities),
        )

    @property
    def active(self) -> bool:
        return bool(self.methods or self.scenarios or self.cities)

    def __call__(self, spec: RunSpec) -> bool:
        scenarios = {spec.scenario.upper(), spec.tag("cell").upper()}
        return (
            (not self.methods or spec.row in self.methods)
            and (not self.scenarios or bool(scenarios & self.scenarios))
            and (not self.cities or spec.city in self.cities)
        )

    def check(self, suite: str, specs: Iterable[RunSpec]) -> None:
        """ModevolveError naming the values the suite has none of, or saying that no run has
        them all."""
        specs = list(specs)
        for flag, given, have in (
            ("--method", self.methods, {s.row for s in specs}),
            (
                "--scenario",
                self.scenarios,
                {s.scenario.upper() for s in specs} | {s.tag("cell").upper() for s in specs} - {""},
            ),
            ("--city", self.cities, {s.city for s in specs}),
        ):
            unknown = sorted(given - have)
            if unknown:
                raise ModevolveError(
                    f"{flag}: suite {suite} has no runs of {', '.join(unknown)} "
                    f"(have: {', '.join(sorted(have))})"
                )
        if self.active and not any(self(s) for s in specs):
            raise ModevolveError(f"suite {suite} has no run with all of the options given")
