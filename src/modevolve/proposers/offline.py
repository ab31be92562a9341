"""The offline proposer (no LLM): answers prompts with objectives from a component library.

Its answers are in the paper's JSON format, so they go through the same extraction and checking
as an LLM's. W1 draws a new combination; W2 keeps at least half of the parent's components and
perturbs their weights log-normally (and may add a temporal or a load term, as its instruction
block asks); W3 recombines part of the parent with a fresh draw and always adds a component the
parent lacks. A parent it cannot read (not written in its canonical form) is answered as W1, with
a note. Deterministic: the same seed and request give the same text.
"""

from __future__ import annotations

import json
import math
import zlib

import numpy as np

from modevolve.proposers.base import OFFLINE_LABEL, Concurrency, Proposal, ProposalRequest
from modevolve.proposers.components import (
    BY_NAME,
    LIBRARIES,
    Component,
    Term,
    read_terms,
    render_code,
    round_weight,
)

MAX_TERMS = 5
#: Sigma of the log-normal weight perturbation of W2 (and, halved, of W3's kept terms).
WEIGHT_SIGMA = 0.5
_TEMPORAL = ("first_job_wait", "earliness", "availability_delay", "busy_taxi")
_TEMPORAL_BEST = (*_TEMPORAL, "reach_time", "dropoff_time")
_CORE = ("first_job_wait", "pickup_distance", "availability_delay", "first_job_wait_sq")
#: Core terms of the `best` library add the chain-aware times (`components.EXTENDED`).
_CORE_BEST = (*_CORE, "reach_time", "dropoff_time")
_OPERATOR_CODE = {"W1": 1, "W2": 2, "W3": 3}


class OfflineProposer:
    """Objective code without an LLM, labelled "offline proposer (no LLM)" in every record.

    `library`: the component library (`components.LIBRARIES`): `paper` (the default) or `best`
    (adds the chain-aware reach and drop-off times; the `best` preset)."""

    name = "offline"
    label = OFFLINE_LABEL
    concurrency: Concurrency = "process"

    def __init__(self, seed: int = 0, library: str = "paper") -> None:
        if not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {seed!r}")
        if library not in LIBRARIES:
            raise ValueError(f"library must be one of {', '.join(LIBRARIES)}, got {library!r}")
        self.seed = seed
        self.library = library

    def __repr__(self) -> str:
        return f"OfflineProposer(seed={self.seed}, library={self.library!r})"

    def with_library(self, library: str) -> OfflineProposer:
        """The same proposer drawing from another component library."""
        return OfflineProposer(self.seed, library)

    def rng(self, req: ProposalRequest) -> np.random.Generator:
        """The generator of one request: a function of the seed and the request's identity."""
        parent = zlib.crc32(req.parent.code.encode()) if req.parent is not None else 0
        key = [
            self.seed,
            req.rng_seed,
            req.individual,
            req.step,
            req.sample,
            _OPERATOR_CODE[req.operator],
            parent,
        ]
        return np.random.default_rng(np.random.SeedSequence(key))

    def propose(self, req: ProposalRequest) -> Proposal:
        rng = self.rng(req)
        parent = req.parent.code if req.parent else None
        terms, how, notes = self.draw(req.operator, parent, rng, self.library)
        description = f"[{OFFLINE_LABEL}] {how}: " + "; ".join(
            f"cost{i} {t.component.description} (weight {t.weight:g})"
            for i, t in enumerate(terms, 1)
        )
        text = json.dumps({"obj_description": description, "obj_code": render_code(terms)})
        return Proposal(text=text, proposer=self.label, cached=False, notes=notes)

    def draw(
        self,
        operator: str,
        parent_code: str | None,
        rng: np.random.Generator,
        library: str = "paper",
    ) -> tuple[tuple[Term, ...], str, tuple[str, ...]]:
        """The terms of an answer, how they were made, and notes."""
        if operator == "W1":
            return random_terms(rng, library), "W1 new combination", ()
        parent = read_terms(parent_code) if parent_code is not None else None
        if parent is None:
            note = (
                f"{operator}: the parent objective is not in the offline proposer's canonical "
                "form (e.g. written by an LLM); answered as W1 with a new combination"
            )
            return (
                random_terms(rng, library),
                f"W1 new combination (parent unreadable for {operator})",
                (note,),
            )
        if operator == "W2":
            return improve(parent, rng, library), "W2 refined the parent", ()
        return innovate(parent, rng, library), "W3 recombined the parent with new components", ()


def draw_weight(comp: Component, rng: np.random.Generator) -> float:
    """A weight 10**U(low, high) of the component's log10 range, to 2 significant digits."""
    lo, hi = comp.log10_weight
    return round_weight(10.0 ** rng.uniform(lo, hi))


def new_term(comp: Component, rng: np.random.Generator) -> Term:
    params = tuple((key, int(rng.choice(values))) for key, values in comp.params)
    return Term(comp.name, draw_weight(comp, rng), params)


def _pick(rng: np.random.Generator, pool: list[Component]) -> Component:
    """One component of `pool`, with chances proportional to their priors."""
    x = rng.random() * sum(c.prior for c in pool)
    for c in pool:
        x -= c.prior
        if x < 0:
            return c
    return pool[-1]


_SIZE_CHANCES = np.array([0.4, 0.3, 0.2, 0.1])
#: Chance that W2 keeps the parent's structure and only perturbs its weights.
REWEIGHT_ONLY = 0.4


def random_terms(rng: np.random.Generator, library: str = "paper") -> tuple[Term, ...]:
    """W1: a time core term, a load term (80 %), and random others: 2-5 terms in all, sparse
    objectives likelier (2, 3, 4, 5 terms with chances 0.4, 0.3, 0.2, 0.1)."""
    comps = LIBRARIES[library]
    n = 2 + int(rng.choice(MAX_TERMS - 1, p=_SIZE_CHANCES))
    chosen = [_pick(rng, [BY_NAME[k] for k in (_CORE_BEST if library == "best" else _CORE)])]
    if rng.random() < 0.8:
        chosen.append(_pick(rng, [c for c in comps if c.group == "load"]))
    while len(chosen) < n:
        names = {c.name for c in chosen}
        chosen.append(_pick(rng, [c for c in comps if c.name not in names]))
    return tuple(new_term(c, rng) for c in chosen)


def perturb(term: Term, rng: np.random.Generator, sigma: float = WEIGHT_SIGMA) -> Term:
    """The term with its weight multiplied by exp(N(0, sigma)) (log-normal)."""
    w = round_weight(term.weight * math.exp(rng.normal(0.0, sigma)))
    return Term(term.name, w if w > 0 else term.weight, term.params)


def _missing(
    terms: list[Term], names: tuple[str, ...] | None = None, library: str = "paper"
) -> list[Component]:
    have = {t.name for t in terms}
    pool = LIBRARIES[library] if names is None else tuple(BY_NAME[k] for k in names)
    return [c for c in pool if c.name not in have]


def improve(
    parent: tuple[Term, ...], rng: np.random.Generator, library: str = "paper"
) -> tuple[Term, ...]:
    """W2: keep at least half of the parent's terms (in order) with perturbed weights; maybe add
    a temporal-alignment term (50 %) and reweight or add a load term (resource weighting, 30 %).
    With chance `REWEIGHT_ONLY` it only perturbs the weights of all the parent's terms."""
    n = len(parent)
    if rng.random() < REWEIGHT_ONLY:  # pure refinement: the parent's structure, new weights
        return tuple(perturb(t, rng) for t in parent)
    keep = int(rng.integers(math.ceil(n / 2), n + 1))
    idx = sorted(int(i) for i in rng.choice(n, size=keep, replace=False))
    terms = [perturb(parent[i], rng) for i in idx]
    if len(terms) < MAX_TERMS and rng.random() < 0.5:
        pool = _missing(terms, _TEMPORAL_BEST if library == "best" else _TEMPORAL)
        if pool:
            terms.append(new_term(_pick(rng, pool), rng))
    if rng.random() < 0.3:
        loads = [i for i, t in enumerate(terms) if t.component.group == "load"]
        if loads:
            i = loads[0]
            t = terms[i]
            terms[i] = Term(t.name, round_weight(t.weight * 10 ** rng.uniform(-0.5, 0.5)), t.params)
        elif len(terms) < MAX_TERMS:
            pool = [c for c in LIBRARIES[library] if c.group == "load"]
            terms.append(new_term(_pick(rng, pool), rng))
    return tuple(terms)


def innovate(
    parent: tuple[Term, ...], rng: np.random.Generator, library: str = "paper"
) -> tuple[Term, ...]:
    """W3: part of the parent (lightly perturbed) joined with a fresh draw's terms that the parent
    lacks (half the time led by the first-job wait, the expected-wait goal of the W3 instruction
    block); at least one new component, 5 terms at most."""
    n = len(parent)
    fresh = [t for t in random_terms(rng, library) if t.name not in {p.name for p in parent}]
    goal = BY_NAME["first_job_wait"]
    if goal.name not in {p.name for p in parent} and rng.random() < 0.5:
        # W3 instruction (a): aim level 1 at the expected second-level wait; the first-job wait
        # is that expectation for a taxi's next passenger.
        fresh = [new_term(goal, rng), *(t for t in fresh if t.name != goal.name)]
    if not fresh:
        fresh = [new_term(_pick(rng, _missing(list(parent), library=library)), rng)]
    keep = int(rng.integers(1, min(n, MAX_TERMS - 1) + 1))
    idx = sorted(int(i) for i in rng.choice(n, size=keep, replace=False))
    terms = [perturb(parent[i], rng, WEIGHT_SIGMA / 2) for i in idx]
    order = rng.permutation(len(fresh))
    for i in order[: MAX_TERMS - len(terms)]:
        terms.append(fresh[int(i)])
    return tuple(terms)
