"""The one registry of methods: every name `modevolve simulate --method`, `run_method` and a
suite's `RunSpec` can use, with how it is shown (label, table category) and built.

A method is one `Method`; `register(Method(...))` adds it. A planner method names its factory
(`PlannerFactory`: a `PlannerRequest` in, a `Planner` out) as ``"module:function"``, imported
only when the planner is made, so listing the methods never imports the solver stack or an
optional extra. A variant (`base` + `options`) is a labelled configuration of another method,
e.g. ``distance`` is ``two-level`` with ``objective="distance"``. Methods of kind ``evolve`` and
``transfer`` are run by the experiment runner, not through a planner.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal

from modevolve.errors import ModevolveError

if TYPE_CHECKING:
    from modevolve.scenarios import Scenario
    from modevolve.sim import Planner, Semantics, SimResult

__all__ = [
    "REGISTRY",
    "Extra",
    "Method",
    "MethodRegistry",
    "MethodUnavailable",
    "PlannerRequest",
    "get_method",
    "register",
]

Kind = Literal["planner", "evolve", "transfer"]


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

    def message(self, method: str) -> str:
        return f"method {method!r} needs {self.needs} (the `{self.name}` extra): {self.install()}"

    def require(self, method: str) -> None:
        """Raise `MethodUnavailable` (why and how to get it) unless every module imports."""
        for module in self.modules:
            try:
                importlib.import_module(module)
            except ImportError:
                raise MethodUnavailable(self.message(method)) from None


@dataclass(frozen=True, slots=True)
class PlannerRequest:
    """What a factory may use: the scenario (searches and the clairvoyant need it), the seed, a
    saved `model`, the search's `proposer` / budget, the semantics and the method's `options`."""

    scenario: Scenario | None = None
    seed: int = 0
    model: str | None = None
    proposer: str = "auto"
    population: int | None = None
    iterations: int | None = None
    semantics: Semantics = "paper"
    options: Mapping[str, Any] = field(default_factory=dict)


PlannerFactory = Callable[[PlannerRequest], "Planner"]
Simulation = Callable[["Scenario", PlannerRequest], "SimResult"]


def _resolve(ref: str | Callable[..., Any]) -> Callable[..., Any]:
    if not isinstance(ref, str):
        return ref
    module, _, attr = ref.partition(":")
    fn: Callable[..., Any] = getattr(importlib.import_module(module), attr)
    return fn


@dataclass(frozen=True, slots=True)
class Method:
    """One method. `factory` builds its planner (``"module:function"`` or a callable);
    `simulation` replaces `simulate(scenario, planner)` for a method with its own (the
    clairvoyant reference); `base` + `options` make it a variant of another method. `kind`:
    ``planner`` (one simulation of its planner), ``evolve`` (harmony search over prompts, then a
    replay of the best; `options["preset"]`) or ``transfer`` (replay another run's best).
    `searches`: its result depends on a search seed and it takes the suite's search budget.
    `needs_scenario`: its factory reads the scenario. `cli`: listed by `modevolve simulate`."""

    name: str
    label: str = ""
    category: str = "Other"
    description: str = ""
    factory: str | PlannerFactory | None = None
    simulation: str | Simulation | None = None
    base: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    kind: Kind = "planner"
    extra: Extra | None = None
    searches: bool = False
    needs_scenario: bool = False
    cli: bool = False

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.name)

    @property
    def module(self) -> str:
        """The module that implements the method's planner ('' for none)."""
        ref = self.factory
        if ref is None:
            return ""
        return ref.partition(":")[0] if isinstance(ref, str) else ref.__module__

    def _check(self, request: PlannerRequest) -> None:
        if self.kind != "planner":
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
        if self.base is None:
            return self, request
        options = {**request.options, **self.options}
        return REGISTRY[self.base]._resolved(replace(request, options=options))

    def planner(self, request: PlannerRequest) -> Planner:
        """The method's planner for `request` (a variant: its base's with its options)."""
        method, request = self._resolved(request)
        method._check(request)
        if method.factory is None:
            raise MethodUnavailable(f"method {method.name!r} has no planner")
        planner: Planner = _resolve(method.factory)(request)
        return planner

    def run(self, scenario: Scenario, request: PlannerRequest, interval: int | None) -> SimResult:
        """Simulate the method on `scenario` (its own simulation where it has one)."""
        method, request = self._resolved(replace(request, scenario=scenario))
        if method.simulation is not None:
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


class MethodRegistry(Mapping[str, Method]):
    """Methods by name, in registration order."""

    def __init__(self) -> None:
        self._methods: dict[str, Method] = {}

    def register(self, method: Method, *, replace: bool = False) -> Method:
        """Add `method` (an existing name only with `replace`); returns it."""
        if method.name in self._methods and not replace:
            raise ValueError(f"method {method.name!r} is already registered")
        self._methods[method.name] = method
        return method

    def unregister(self, name: str) -> None:
        self._methods.pop(name, None)

    def __getitem__(self, name: str) -> Method:
        return self._methods[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._methods)

    def __len__(self) -> int:
        return len(self._methods)

    def get_method(self, name: str) -> Method:
        """The method `name`, or `MethodUnavailable` listing the registered ones."""
        try:
            return self._methods[name]
        except KeyError:
            raise MethodUnavailable(
                f"unknown method {name!r}; choose one of {', '.join(self.simulated())}"
            ) from None

    def simulated(self) -> Mapping[str, str]:
        """The methods of `modevolve simulate --method`, name -> description (a live view)."""
        return _Descriptions(self, lambda m: m.cli)

    def provided_by(self, package: str) -> Mapping[str, str]:
        """The methods whose planner a module of `package` implements, name -> description."""
        return _Descriptions(
            self, lambda m: m.module == package or m.module.startswith(package + ".")
        )

    def variants_of(self, base: str) -> tuple[Method, ...]:
        return tuple(m for m in self._methods.values() if m.base == base)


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


REGISTRY = MethodRegistry()
register = REGISTRY.register
get_method = REGISTRY.get_method

# ---------------------------------------------------------------------------------------------
# The package's methods: one line each (the factory lives beside the planner).

RL = Extra("rl", "PyTorch", ("torch",))
_MANUAL, _RL, _LLM = "Manual objectives", "RL methods", "LLM methods"
_HYBRID, _BEYOND = "Hybrid", "Beyond the paper"
_DISPATCH, _BASE = "modevolve.dispatch.registry", "modevolve.baselines"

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
        "Clairvoyant reference",
        _BEYOND,
        "reference, not a policy: all requests known at t=0, planned once",
        factory=f"{_BASE}.clairvoyant:clairvoyant_planner",
        simulation=f"{_BASE}.clairvoyant:clairvoyant_simulation",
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
        factory=f"{_BASE}.llm_methods:funsearch_planner",
        searches=True,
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
        factory=f"{_BASE}.llm_methods:eoh_planner",
        searches=True,
        needs_scenario=True,
        cli=True,
    )
)
# The manual objectives (`modevolve.dispatch.objectives.MANUAL_OBJECTIVES`), each a two-level
# variant of the objective's name.
register(
    Method("distance", "Distance", _MANUAL, base="two-level", options={"objective": "distance"})
)
register(
    Method(
        "distance-utilization",
        "Distance x Utilization",
        _MANUAL,
        base="two-level",
        options={"objective": "distance-utilization"},
    )
)
register(
    Method(
        "temporal-utilization",
        "Temporal x Utilization",
        _MANUAL,
        base="two-level",
        options={"objective": "temporal-utilization"},
    )
)
register(
    Method(
        "default",
        "Distance x Temporal x Utilization (default)",
        _MANUAL,
        base="two-level",
        options={"objective": "default"},
    )
)
register(
    Method(
        "first-job-wait",
        "First-job wait (manual yardstick)",
        _BEYOND,
        base="two-level",
        options={"objective": "first-job-wait"},
    )
)
register(
    Method(
        "ours", "Ours (paper)", _HYBRID, kind="evolve", options={"preset": "paper"}, searches=True
    )
)
register(
    Method(
        "ours-best",
        "Ours (best)",
        _HYBRID,
        kind="evolve",
        options={"preset": "best"},
        searches=True,
    )
)
register(
    Method(
        "transfer",
        "Ours, transferred objective",
        _HYBRID,
        kind="transfer",
        options={"preset": "paper"},
        searches=True,
    )
)
