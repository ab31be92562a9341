"""The one registry of methods: every name `modevolve simulate --method`, `make_planner`,
`run_method` and a suite's `RunSpec` can use, with how it is shown (label, table category), built
and run, so that no caller tests a method's name.

A method is one `Method`; `register(Method(...))` adds it. A planner method names its factory
(`PlannerFactory`: a `PlannerRequest` in, a `Planner` out) as ``"module:function"``, imported
only when the planner is made, so listing the methods never imports the solver stack or an
optional extra; a search method names its `searcher` (a `PlannerRequest` in, a `Searched` out:
the planner and what the search found). A variant (`base` + `options`) is a labelled
configuration of another method, e.g. ``distance`` is ``two-level`` with
``objective="distance"``. A method with an `experiment` (the evolution, the transfer) is run by
the experiment runner through that function instead of one simulation of a planner.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sized
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from modevolve import optional
from modevolve.errors import ModevolveError
from modevolve.named_registry import NamedRegistry

if TYPE_CHECKING:
    from modevolve.scenarios import Scenario
    from modevolve.sim import Planner, Semantics, SimResult

__all__ = [
    "MANUAL_OBJECTIVE_NAMES",
    "MANUAL_OBJECTIVE_SPECS",
    "METHODS",
    "REGISTRY",
    "REPOSITIONS",
    "Budget",
    "Extra",
    "Found",
    "ManualObjective",
    "Method",
    "MethodRegistry",
    "MethodUnavailable",
    "PlannerRequest",
    "Searched",
    "get_method",
    "make_planner",
    "method_info",
    "register",
    "run_method",
    "search_planner",
    "with_reposition",
]


class MethodUnavailable(ModevolveError):
    """The method is not registered or an optional extra it needs is not installed."""


@dataclass(frozen=True, slots=True)
class Extra:
    """An optional extra of the package (`pip install 'modevolve[name]'`): `needs` says what it
    brings in words, `modules` are imported to tell whether it is installed."""

    name: str
    needs: str
    modules: tuple[str, ...]

    def install(self) -> str:
        return f"pip install 'modevolve[{self.name}]'"

    def require(self, method: str) -> None:
        """Raise `MethodUnavailable` (why and how to get it) unless every module imports: one
        that is missing, or installed but broken (`modevolve.optional.unusable`)."""
        needs = f"method {method!r} needs {self.needs} (the `{self.name}` extra)"
        for module in self.modules:
            why = optional.unusable(module, needs, self.install())
            if why is not None:
                raise MethodUnavailable(why)


@dataclass(frozen=True, slots=True)
class Budget:
    """A search method's budget in a suite: population x iterations (FunSearch: 1 x samples).
    `modevolve.experiments.suites.SearchBudget` adds the harmony search's other settings."""

    population: int = 5
    iterations: int = 10


@dataclass(frozen=True, slots=True)
class PlannerRequest:
    """What a factory may use: the scenario (searches and the clairvoyant need it), the seed, a
    saved `model`, the search's `proposer` / budget, the semantics and the method's `options`.
    `reposition` (one of `REPOSITIONS`) wraps the method's planner in that repositioning policy
    (`docs/repositioning.md`); `none` leaves it as it is."""

    scenario: Scenario | None = None
    seed: int = 0
    model: str | None = None
    proposer: str = "auto"
    population: int | None = None
    iterations: int | None = None
    semantics: Semantics = "paper"
    options: Mapping[str, Any] = field(default_factory=dict)
    reposition: str = "none"


#: The repositioning policies of `--reposition`, name -> description; any other than `none`
#: wraps a method's planner (`_REPOSITIONING`, imported when a planner is made).
REPOSITIONS: Mapping[str, str] = {
    "none": "idle taxis stay where they dropped their last passenger (the paper)",
    "lp": "rebalancing LP: move idle taxis to match forecast demand at minimum empty travel",
    "lookahead": "the LP counting taxis freed within the window at their drop-off zones",
}
_REPOSITIONING = "modevolve.reposition.planner:repositioning_planner"


def _check_reposition(name: str) -> None:
    """A policy of `REPOSITIONS` or a file of repositioning objective code."""
    if name not in REPOSITIONS and not Path(name).is_file():
        raise ModevolveError(
            f"unknown repositioning {name!r}; choose one of {', '.join(REPOSITIONS)} "
            "or a file of repositioning objective code"
        )


class Found(Protocol):
    """What a search reports beside its planner (FunSearch / EoH: their `SearchResult`)."""

    @property
    def proposer(self) -> str: ...
    @property
    def best_fitness(self) -> float: ...
    @property
    def samples(self) -> Sized: ...


@dataclass(frozen=True, slots=True)
class Searched:
    """A search's result: the planner of the best it found, and what it found."""

    planner: Planner
    found: Found


PlannerFactory = Callable[[PlannerRequest], "Planner"]
SearchFactory = Callable[[PlannerRequest], Searched]
Simulation = Callable[["Scenario", PlannerRequest], "SimResult"]
#: How an experiment runs a method other than by one simulation of its planner: (the run's
#: spec, its scenario, the bench directory, the run options) -> (the simulation of the result,
#: extra fields of the run's record). See `modevolve.experiments.runner`.
Experiment = Callable[..., tuple["SimResult", dict[str, Any]]]


def _resolve(ref: str | Callable[..., Any]) -> Callable[..., Any]:
    if not isinstance(ref, str):
        return ref
    module, _, attr = ref.partition(":")
    fn: Callable[..., Any] = getattr(importlib.import_module(module), attr)
    return fn


def _module_of(ref: str | Callable[..., Any] | None) -> str:
    if ref is None:
        return ""
    return ref.partition(":")[0] if isinstance(ref, str) else ref.__module__


@dataclass(frozen=True, slots=True)
class Method:
    """One method and everything a caller would otherwise decide from its name.

    How it is built: `factory` (its planner, ``"module:function"`` or a callable), `searcher`
    (a search that returns its planner and what it found), `simulation` (replaces
    `simulate(scenario, planner)`: the clairvoyant reference), `base` + `options` (a variant of
    another method; `options` also go to the method's own factory). How an experiment runs it:
    `experiment` (``None``: one simulation of its planner). `budget`: it searches, with this
    default budget (a suite's run passes the search budget and the proposer). `seeded`: its
    result depends on the run's seed beyond a search (a training seed, a source run), so suites
    repeat it. `cost`: its rough cost relative to a plain simulation (progress estimates).
    `reference`: a yardstick, never a table's best. `needs_source`: a run replays another run's
    result (`RunSpec.source`). `needs_scenario`: its factory reads the scenario. `cli`: listed
    by `modevolve simulate`."""

    name: str
    label: str = ""
    category: str = "Other"
    description: str = ""
    factory: str | PlannerFactory | None = None
    searcher: str | SearchFactory | None = None
    simulation: str | Simulation | None = None
    base: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    experiment: str | Experiment | None = None
    extra: Extra | None = None
    budget: Budget | None = None
    seeded: bool = False
    cost: float = 1.0
    reference: bool = False
    needs_source: bool = False
    needs_scenario: bool = False
    cli: bool = False

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.name)

    @property
    def searches(self) -> bool:
        """Its result depends on a search (it takes a search budget and a proposer)."""
        return self.budget is not None

    @property
    def repeats(self) -> bool:
        """A suite runs it once per repetition (a search seed or a training seed)."""
        return self.searches or self.seeded

    @property
    def kind(self) -> str:
        """How it runs, in words for a listing: ``planner`` or its experiment's name."""
        if self.experiment is None:
            return "planner"
        ref = self.experiment
        return ref.partition(":")[2] if isinstance(ref, str) else ref.__name__

    @property
    def module(self) -> str:
        """The module that implements the method's planner ('' for none)."""
        return _module_of(self.factory) or _module_of(self.searcher)

    def run_experiment(self) -> Experiment | None:
        """The function an experiment runs this method with (None: simulate its planner)."""
        return None if self.experiment is None else _resolve(self.experiment)

    def _check(self, request: PlannerRequest) -> None:
        if self.experiment is not None:
            raise MethodUnavailable(
                f"method {self.name!r} is run by the experiments, not simulated"
            )
        if self.extra is not None:
            self.extra.require(self.name)
        if self.needs_scenario and request.scenario is None:
            why = " (it searches on it first)" if self.searches else ""
            raise ModevolveError(f"method {self.name!r} needs the scenario{why}: pass it")

    def _resolved(self, request: PlannerRequest) -> tuple[Method, PlannerRequest]:
        """The method that builds the planner (a variant's base) and the request it gets."""
        options = {**request.options, **self.options}
        request = replace(request, options=options) if self.options else request
        if self.base is None:
            return self, request
        return REGISTRY[self.base]._resolved(request)

    def planner(self, request: PlannerRequest) -> Planner:
        """The method's planner for `request` (a variant: its base's with its options; a
        search: the planner of the best it found)."""
        method, request = self._resolved(request)
        if method.searcher is not None:
            return with_reposition(method.searched(request).planner, request)
        method._check(request)
        if method.factory is None:
            raise MethodUnavailable(f"method {method.name!r} has no planner")
        planner: Planner = _resolve(method.factory)(request)
        return with_reposition(planner, request)

    def searched(self, request: PlannerRequest) -> Searched:
        """Search (a search method), then its planner and what it found."""
        method, request = self._resolved(request)
        method._check(request)
        if method.searcher is None:
            raise MethodUnavailable(f"method {method.name!r} does not search")
        result: Searched = _resolve(method.searcher)(request)
        return result

    def run(self, scenario: Scenario, request: PlannerRequest, interval: int | None) -> SimResult:
        """Simulate the method on `scenario` (its own simulation where it has one)."""
        method, request = self._resolved(replace(request, scenario=scenario))
        if method.simulation is not None:
            if request.reposition != "none":
                raise MethodUnavailable(
                    f"method {method.name!r} plans once with every request known; "
                    "--reposition applies to the methods that plan step by step"
                )
            method._check(request)
            result: SimResult = _resolve(method.simulation)(scenario, request)
            return result
        from modevolve.sim import simulate  # keeps start-up light: --help imports this module

        planner = method.planner(request)
        return simulate(scenario, planner, semantics=request.semantics, interval=interval)

    def row(self) -> dict[str, str]:
        """The method as a listing shows it (`modevolve methods`)."""
        return {
            "name": self.name,
            "label": self.label,
            "category": self.category,
            "kind": self.kind,
            "variant_of": self.base or "",
            "needs": self.extra.install() if self.extra else "",
            "description": self.description,
        }


class MethodRegistry(NamedRegistry[Method]):
    """Methods by name, in registration order."""

    def __init__(self) -> None:
        super().__init__("method", MethodUnavailable)

    def choices(self) -> Iterable[str]:
        return self.simulated()

    def get_method(self, name: str) -> Method:
        """The method `name`, or `MethodUnavailable` listing the registered ones."""
        return self.lookup(name)

    def info(self, name: str) -> Method:
        """The method `name` for reports: an unknown name is an unregistered planner of that
        name (its label is its name)."""
        return self._entries.get(name) or Method(name)

    def simulated(self) -> Mapping[str, str]:
        """The methods of `modevolve simulate --method`, name -> description (a live view)."""
        return _Descriptions(self, lambda m: m.cli)

    def provided_by(self, package: str) -> Mapping[str, str]:
        """The methods whose planner a module of `package` implements, name -> description."""
        return _Descriptions(
            self, lambda m: m.module == package or m.module.startswith(package + ".")
        )

    def variants_of(self, base: str) -> tuple[Method, ...]:
        return tuple(m for m in self._entries.values() if m.base == base)


class _Descriptions(Mapping[str, str]):
    """A live view of the registry: the selected methods' descriptions by name."""

    def __init__(self, registry: MethodRegistry, keep: Callable[[Method], bool]) -> None:
        self._registry, self._keep = registry, keep

    def _selected(self) -> dict[str, str]:
        return {n: m.description for n, m in self._registry.items() if self._keep(m)}

    def __getitem__(self, name: str) -> str:
        return self._selected()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._selected())

    def __len__(self) -> int:
        return len(self._selected())

    def __repr__(self) -> str:
        return repr(self._selected())


def with_reposition(planner: Planner, request: PlannerRequest) -> Planner:
    """`planner` composed with `request.reposition` (itself for `none`)."""
    _check_reposition(request.reposition)
    if request.reposition == "none":
        return planner
    wrapped: Planner = _resolve(_REPOSITIONING)(planner, request)
    return wrapped


REGISTRY = MethodRegistry()
register = REGISTRY.register
get_method = REGISTRY.get_method
method_info = REGISTRY.info
#: The methods of `modevolve simulate --method`, name -> description (read from the registry,
#: without importing the solver stack).
METHODS: Mapping[str, str] = REGISTRY.simulated()


def _request(
    scenario: Scenario | None,
    seed: int,
    model: str | None,
    proposer: str,
    population: int | None,
    iterations: int | None,
    semantics: Semantics,
    options: Mapping[str, Any],
) -> PlannerRequest:
    return PlannerRequest(
        scenario, seed, model, proposer, population, iterations, semantics, dict(options)
    )


def make_planner(
    method: str = "two-level",
    *,
    scenario: Scenario | None = None,
    seed: int = 0,
    model: str | None = None,
    proposer: str = "auto",
    population: int | None = None,
    iterations: int | None = None,
    semantics: Semantics = "paper",
    reposition: str = "none",
    **options: Any,
) -> Planner:
    """The planner of a registered method; `options` go to its factory (the two-level
    dispatcher's objective, tie_seed...); `reposition` composes it with a repositioning policy.

    `model` is a saved Full RL table or RL-Seq policy; without it they train on first use.
    FunSearch and EoH search on `scenario` first (with `proposer`: offline, llm or auto) and
    return a planner with the best priority function found (`search_planner` returns what the
    search found too).
    """
    request = _request(scenario, seed, model, proposer, population, iterations, semantics, options)
    return REGISTRY.get_method(method).planner(replace(request, reposition=reposition))


def search_planner(
    method: str,
    *,
    scenario: Scenario,
    seed: int = 0,
    proposer: str = "auto",
    population: int | None = None,
    iterations: int | None = None,
    semantics: Semantics = "paper",
    **options: Any,
) -> Searched:
    """Search with a search method (FunSearch, EoH) on `scenario`: the best's planner and what
    the search found."""
    request = _request(scenario, seed, None, proposer, population, iterations, semantics, options)
    return REGISTRY.get_method(method).searched(request)


#: The keywords of `run_method` that set a search (FunSearch, EoH), not the factory's options.
_SEARCH_KEYS = ("proposer", "population", "iterations")


def run_method(
    scenario: Scenario,
    method: str = "two-level",
    *,
    semantics: Semantics = "paper",
    interval: int | None = None,
    seed: int = 0,
    model: str | None = None,
    reposition: str = "none",
    **options: Any,
) -> SimResult:
    """Simulate `method` on `scenario`; `options` as for `make_planner` (proposer, population,
    iterations of a search, the rest to the factory; `reposition` a repositioning policy). The
    clairvoyant reference plans once with every request known at t=0 (its own simulation);
    every other method goes through `simulate`."""
    search = {k: options.pop(k) for k in _SEARCH_KEYS if k in options}
    request = PlannerRequest(
        scenario, seed, model, semantics=semantics, options=options, reposition=reposition, **search
    )
    return REGISTRY.get_method(method).run(scenario, request, interval)


@dataclass(frozen=True, slots=True)
class ManualObjective:
    """A manual level-1 objective, declared once: `weights` of the cost components
    (`modevolve.dispatch.objectives.COMPONENTS`) and of the load square (`load_weight`), which
    `modevolve.dispatch.objectives.MANUAL_OBJECTIVES` builds, and the label and table category
    of its method (a two-level variant of its name)."""

    name: str
    label: str
    category: str
    weights: Mapping[str, float]
    load_weight: float
    description: str


# ---------------------------------------------------------------------------------------------
# The package's methods: one line each (the factory lives beside the planner).

RL = Extra("rl", "PyTorch", ("torch",))
_MANUAL, _RL, _LLM = "Manual objectives", "RL methods", "LLM methods"
_HYBRID, _BEYOND = "Hybrid", "Beyond the paper"
_DISPATCH, _BASE = "modevolve.dispatch.registry", "modevolve.baselines"
_SEARCH = f"{_BASE}.llm_search.factory:searched"
_EXPERIMENT = "modevolve.experiments.runner"

#: The manual objectives of Tables 1-2 and a yardstick beyond the paper.
MANUAL_OBJECTIVE_SPECS: tuple[ManualObjective, ...] = (
    ManualObjective("distance", "Distance", _MANUAL, {"c1": 1, "c2": 1}, 0, "Distance: c1 + c2"),
    ManualObjective(
        "distance-utilization",
        "Distance x Utilization",
        _MANUAL,
        {"c1": 1, "c2": 1},
        100,
        "Distance x Utilization: c1+c2+100c4",
    ),
    ManualObjective(
        "temporal-utilization",
        "Temporal x Utilization",
        _MANUAL,
        {"c3": 1},
        100,
        "Temporal x Utilization: c3 + 100 c4",
    ),
    ManualObjective(
        "default",
        "Distance x Temporal x Utilization (default)",
        _MANUAL,
        {"c1": 1, "c2": 1, "c3": 1},
        100,
        "Distance x Temporal x Utilization (the paper's default): c1 + c2 + c3 + 100 c4",
    ),
    ManualObjective(
        "first-job-wait",
        "First-job wait (manual yardstick)",
        _BEYOND,
        {"first_job_wait": 1},
        1e4,
        "Not in the paper: each passenger's wait as its taxi's next job + 1e4 c4",
    ),
)
MANUAL_OBJECTIVE_NAMES: tuple[str, ...] = tuple(o.name for o in MANUAL_OBJECTIVE_SPECS)

register(
    Method(
        "two-level",
        description="the paper's two-level dispatcher with a level-1 objective (--objective)",
        factory=f"{_DISPATCH}:two_level_planner",
        cli=True,
    )
)
register(
    Method(
        "greedy",
        "Greedy nearest taxi",
        _BEYOND,
        "nearest-available-taxi greedy, FIFO by request time",
        factory=f"{_DISPATCH}:greedy_planner",
        cli=True,
    )
)
register(
    Method(
        "insertion",
        "Batch insertion",
        _BEYOND,
        "batch cheapest insertion + relocate local search (FleetPy / MATSim-DRT style)",
        factory=f"{_BASE}.insertion:insertion_planner",
        cli=True,
    )
)
register(
    Method(
        "full-rl",
        "Full RL",
        _RL,
        "Full RL (Xu et al. 2018): TD(0) value table, max-advantage matching "
        "(trains on first use, cached)",
        factory=f"{_BASE}.full_rl:full_rl_planner",
        seeded=True,
        cli=True,
    )
)
register(
    Method(
        "rl-seq",
        "Default + RL-Seq",
        _RL,
        "default objective + learned pointer sequencing (Nazari et al. 2018); needs modevolve[rl]",
        factory=f"{_BASE}.rl_seq:rl_seq_planner",
        extra=RL,
        cli=True,
    )
)
register(
    Method(
        "clairvoyant",
        "Clairvoyant reference (local search with every request known; not a bound)",
        _BEYOND,
        "reference, not a policy: all requests known at t=0, planned once",
        factory=f"{_BASE}.clairvoyant:clairvoyant_planner",
        simulation=f"{_BASE}.clairvoyant:clairvoyant_simulation",
        cost=4.0,
        reference=True,
        needs_scenario=True,
        cli=True,
    )
)
register(
    Method(
        "funsearch",
        "FunSearch",
        _LLM,
        "FunSearch-style LLM-only search of a priority function (20 samples, islands)",
        searcher=_SEARCH,
        options={"search": "funsearch"},
        budget=Budget(population=1, iterations=20),
        needs_scenario=True,
        cli=True,
    )
)
register(
    Method(
        "eoh",
        "EoH",
        _LLM,
        "EoH-style LLM-only search of thought + priority function (population 5, 10 gens)",
        searcher=_SEARCH,
        options={"search": "eoh"},
        budget=Budget(),
        needs_scenario=True,
        cli=True,
    )
)
for _o in MANUAL_OBJECTIVE_SPECS:  # each a two-level variant of the objective's name
    register(
        Method(_o.name, _o.label, _o.category, base="two-level", options={"objective": _o.name})
    )
register(
    Method(
        "ours",
        "Ours (paper)",
        _HYBRID,
        experiment=f"{_EXPERIMENT}:evolution",
        options={"preset": "paper"},
        budget=Budget(),
    )
)
register(
    Method(
        "ours-best",
        "Ours (best)",
        _HYBRID,
        experiment=f"{_EXPERIMENT}:evolution",
        options={"preset": "best"},
        budget=Budget(population=10, iterations=40),
    )
)
register(
    Method(
        "transfer",
        "Ours, transferred objective",
        _HYBRID,
        experiment=f"{_EXPERIMENT}:transfer",
        options={"preset": "paper"},
        seeded=True,
        needs_source=True,
    )
)
