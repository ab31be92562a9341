"""The offline proposer (no LLM) for FunSearch and EoH: priority functions from a component library.

Each component is one `cN = <expr>` line over the same locals (`taxi`, `passenger`, `pickup`,
`ride`, `reach`); a program is a weighted sum of 1-5 of them, weights drawn on a log10 scale.
Answers are text in the format the prompts ask for (EoH: the idea in braces, then a ```python
block; FunSearch: the `priority_vN` function), so they go through the same extraction, checking
and interpretation as an LLM's. The variation follows the prompt's strategy, reading the shown
programs back from their text:

- best-shot (FunSearch): perturb the best shown program, or recombine the shown programs;
- I1 / E1: a new combination (E1 avoids the parents' components where it can);
- E2: keep the parents' common backbone with fresh weights, add components they lack;
- M1: one structural change (add, drop or swap a component); M2: new weights and parameters;
  M3: simplify (drop the weakest term, round weights).

A shown program it cannot read (e.g. written by an LLM) is treated as absent, with a note.
Deterministic: the same seed and query give the same text.
"""

from __future__ import annotations

import math
import re

import numpy as np

from modevolve.baselines.llm_search.search import SearchRequest, Shown, get_search
from modevolve.proposers import components
from modevolve.proposers.base import OFFLINE_LABEL, Concurrency, Proposal
from modevolve.proposers.components import Component

MAX_TERMS = 5
WEIGHT_SIGMA = 0.5


PARTS: tuple[Component, ...] = (
    Component(
        "reach",
        "reach",
        "when the taxi reaches the pickup (nearest available taxi)",
        (-0.3, 0.3),
        core=True,
    ),
    Component(
        "first_job_wait",
        "max(reach - passenger.arrTime, 0)",
        "first-job wait (the passenger's wait if this taxi serves it next)",
        (-0.2, 0.2),
        core=True,
    ),
    Component(
        "lateness",
        "reach - passenger.arrTime",
        "signed lateness of the taxi at the pickup (negative when early)",
        (-0.5, 0.2),
        core=True,
    ),
    Component(
        "pickup_distance",
        "pickup",
        "pickup distance (empty driving to the passenger)",
        (-1.5, 0.0),
        core=True,
    ),
    Component(
        "wait_square",
        "max(reach - passenger.arrTime, 0) ** 2 / 600",
        "squared first-job wait (long waits weigh more)",
        (-1.0, 0.3),
        core=True,
    ),
    Component(
        "trip_length",
        "ride",
        "trip length (long rides keep the taxi away)",
        (-2.0, -0.5),
    ),
    Component(
        "availability",
        "max(taxi.arrival_time - passenger.arrTime, 0)",
        "availability delay (how long after the request the taxi becomes free)",
        (-1.0, 0.0),
    ),
    Component(
        "earliness",
        "max(passenger.arrTime - reach, 0)",
        "earliness (idle time of a taxi reaching the pickup before the request)",
        (-1.5, -0.3),
    ),
    Component(
        "busy_penalty",
        "(1 if taxi.arrival_time > passenger.arrTime + {slack} else 0)",
        "a penalty for taxis still busy at the request",
        (1.0, 2.5),
        params=(("slack", (0, 60, 120, 300)),),
    ),
    Component(
        "long_wait",
        "max(reach - passenger.arrTime - {cap}, 0)",
        "an extra cost for waits beyond a cap",
        (-0.5, 0.5),
        params=(("cap", (120, 300, 600)),),
    ),
    Component(
        "request_age",
        "passenger.arrTime",
        "request time (older requests first)",
        (-1.5, 0.0),
    ),
    Component(
        "free_again",
        "max(reach, passenger.arrTime) + ride",
        "when the taxi would be free again (drop-off time)",
        (-1.5, -0.3),
    ),
)
BY_NAME = {p.name: p for p in PARTS}
CORE = tuple(p.name for p in PARTS if p.core)
_PREAMBLE = (
    "    taxi = self.taxi[v]",
    "    passenger = self.passenger[p]",
    "    pickup = self.distMatrix[taxi.start_pos][passenger.origin]",
    "    ride = self.distMatrix[passenger.origin][passenger.destination]",
    "    reach = taxi.arrival_time + pickup",
)
_LINE = re.compile(r"^[ \t]+c(\d+) = (.+?)(?:[ \t]+#.*)?$")
_RETURN = re.compile(r"^[ \t]+return (.+)$")
_WTERM = re.compile(r"^\s*(\d+(?:\.\d*)?(?:e[+-]?\d+)?)\s*\*\s*c(\d+)\s*$")


class Term(components.Term):
    """A priority component (of `PARTS`) with its weight and parameter values."""

    __slots__ = ()
    lookup = BY_NAME


def fmt_weight(w: float) -> str:
    """Two significant digits, plain notation."""
    return f"{float(f'{w:.2g}'):g}"


def round_weight(w: float) -> float:
    return float(fmt_weight(w))


def render(terms: tuple[Term, ...], name: str = "priority", doc: str = "") -> str:
    """The canonical priority function of `terms` (1-5 of them)."""
    if not 1 <= len(terms) <= MAX_TERMS:
        raise ValueError(f"a priority has 1-{MAX_TERMS} terms, got {len(terms)}")
    lines = [f"def {name}(self, v, p):"]
    if doc:
        lines.append(f'    """{doc}"""')
    lines += list(_PREAMBLE)
    lines += [
        f"    c{i} = {t.expression()}  # {t.component.description}" for i, t in enumerate(terms, 1)
    ]
    total = " + ".join(f"{fmt_weight(t.weight)} * c{i}" for i, t in enumerate(terms, 1))
    lines.append(f"    return {total}")
    return "\n".join(lines) + "\n"


def read(code: str) -> tuple[Term, ...] | None:
    """The terms of a program in the canonical form, or None."""
    exprs: dict[int, str] = {}
    ret: str | None = None
    for line in code.split("\n"):
        m = _LINE.match(line)
        if m is not None:
            exprs[int(m.group(1))] = m.group(2)
            continue
        r = _RETURN.match(line)
        if r is not None:
            ret = r.group(1)
    if ret is None or not exprs:
        return None
    terms: list[Term] = []
    for piece in ret.split(" + "):
        w = _WTERM.match(piece)
        if w is None or int(w.group(2)) not in exprs:
            return None
        expr = exprs[int(w.group(2))]
        for part in PARTS:
            values = part.match(expr)
            if values is not None:
                terms.append(Term(part.name, float(w.group(1)), tuple(sorted(values.items()))))
                break
        else:
            return None
    if not 1 <= len(terms) <= MAX_TERMS or len({t.name for t in terms}) != len(terms):
        return None
    return tuple(terms)


def describe(terms: tuple[Term, ...]) -> str:
    return " + ".join(f"{fmt_weight(t.weight)} x {t.component.description}" for t in terms)


# ------------------------------------------------------------------------------------------------
# variation


def new_term(part: Component, rng: np.random.Generator) -> Term:
    lo, hi = part.log10_weight
    params = tuple((k, int(rng.choice(vals))) for k, vals in part.params)
    return Term(part.name, round_weight(10.0 ** rng.uniform(lo, hi)), params)


def perturb(t: Term, rng: np.random.Generator, sigma: float = WEIGHT_SIGMA) -> Term:
    w = round_weight(t.weight * math.exp(rng.normal(0.0, sigma)))
    return Term(t.name, w if w > 0 else t.weight, t.params)


def _choice(rng: np.random.Generator, names: list[str]) -> str:
    return names[int(rng.integers(len(names)))]


def random_terms(rng: np.random.Generator, avoid: frozenset[str] = frozenset()) -> tuple[Term, ...]:
    """A core term and 0-3 others; components in `avoid` are skipped where possible."""
    cores = [c for c in CORE if c not in avoid] or list(CORE)
    chosen = [_choice(rng, cores)]
    n = int(rng.integers(1, 5))
    others = [p.name for p in PARTS if p.name not in chosen and p.name not in avoid]
    others = others or [p.name for p in PARTS if p.name not in chosen]
    while len(chosen) < n and others:
        pick = _choice(rng, others)
        chosen.append(pick)
        others.remove(pick)
    return tuple(new_term(BY_NAME[c], rng) for c in chosen)


def _add(terms: list[Term], rng: np.random.Generator) -> None:
    have = {t.name for t in terms}
    pool = [p.name for p in PARTS if p.name not in have]
    if pool and len(terms) < MAX_TERMS:
        terms.append(new_term(BY_NAME[_choice(rng, pool)], rng))


def modify(parent: tuple[Term, ...], rng: np.random.Generator) -> tuple[Term, ...]:
    """M1: one structural change: add, drop or swap a component (weights lightly perturbed)."""
    terms = [perturb(t, rng, 0.2) for t in parent]
    moves = ["add", "swap"] + (["drop"] if len(terms) > 1 else [])
    move = _choice(rng, moves)
    if move == "add" and len(terms) < MAX_TERMS:
        _add(terms, rng)
    elif move == "drop" or (move == "add" and len(terms) >= MAX_TERMS):
        del terms[int(rng.integers(len(terms)))]
        if not terms:
            terms = [new_term(BY_NAME[_choice(rng, list(CORE))], rng)]
    else:
        k = int(rng.integers(len(terms)))
        have = {t.name for t in terms}
        pool = [p.name for p in PARTS if p.name not in have]
        if pool:
            terms[k] = new_term(BY_NAME[_choice(rng, pool)], rng)
    return tuple(terms)


def reweight(parent: tuple[Term, ...], rng: np.random.Generator) -> tuple[Term, ...]:
    """M2: the same components with new weights (log-normal, wider) and maybe new parameters."""
    out = []
    for t in parent:
        t = perturb(t, rng, 0.8)
        if t.component.params and rng.random() < 0.3:
            t = Term(t.name, t.weight, new_term(t.component, rng).params)
        out.append(t)
    return tuple(out)


def simplify(parent: tuple[Term, ...], rng: np.random.Generator) -> tuple[Term, ...]:
    """M3: drop the lowest-weight non-core term (if more than one), round weights to 1 digit."""
    terms = list(parent)
    if len(terms) > 1:
        extra = [i for i, t in enumerate(terms) if not t.component.core] or list(range(len(terms)))
        del terms[min(extra, key=lambda i: terms[i].weight)]
    return tuple(Term(t.name, float(f"{t.weight:.1g}") or t.weight, t.params) for t in terms)


def recombine(parents: list[tuple[Term, ...]], rng: np.random.Generator) -> tuple[Term, ...]:
    """Each component of the parents taken with chance 1/2 (shared ones: geometric mean of the
    weights), at least one core term; then lightly perturbed."""
    names: dict[str, list[Term]] = {}
    for terms in parents:
        for t in terms:
            names.setdefault(t.name, []).append(t)
    out: list[Term] = []
    for name, ts in names.items():
        if len(ts) == len(parents) or rng.random() < 0.5:
            w = math.exp(sum(math.log(t.weight) for t in ts) / len(ts))
            out.append(perturb(Term(name, round_weight(w), ts[-1].params), rng, 0.25))
    if not any(t.component.core for t in out):
        core = [t for ts in names.values() for t in ts if t.component.core]
        out.insert(0, core[0] if core else new_term(BY_NAME[_choice(rng, list(CORE))], rng))
    return tuple(out[:MAX_TERMS])


def backbone(parents: list[tuple[Term, ...]], rng: np.random.Generator) -> tuple[Term, ...]:
    """E2: the components all parents share (else the most frequent one), with fresh weights,
    plus 1-2 components none of them has."""
    counts: dict[str, int] = {}
    for shown in parents:
        for t in shown:
            counts[t.name] = counts.get(t.name, 0) + 1
    common = [n for n, c in counts.items() if c == len(parents)]
    if not common:
        common = [max(counts, key=lambda n: (counts[n], BY_NAME[n].core))]
    terms = [new_term(BY_NAME[n], rng) for n in common[: MAX_TERMS - 1]]
    for _ in range(int(rng.integers(1, 3))):
        pool = [
            p.name for p in PARTS if p.name not in counts and p.name not in {t.name for t in terms}
        ]
        if not pool or len(terms) >= MAX_TERMS:
            break
        terms.append(new_term(BY_NAME[_choice(rng, pool)], rng))
    if len(terms) == len(common) and len(terms) < MAX_TERMS:
        _add(terms, rng)
    return tuple(terms)


class OfflineSearchProposer:
    """FunSearch/EoH answers without an LLM, labelled "offline proposer (no LLM)"."""

    name = "offline"
    label = OFFLINE_LABEL
    concurrency: Concurrency = "process"

    def __init__(self, seed: int = 0) -> None:
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {seed!r}")
        self.seed = seed

    def __repr__(self) -> str:
        return f"OfflineSearchProposer(seed={self.seed})"

    def rng(self, req: SearchRequest) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence([self.seed, *req.key]))

    def propose(self, req: SearchRequest) -> Proposal:
        rng = self.rng(req)
        terms, how, notes = self.draw(req.strategy, req.parents, rng)
        thought = f"{how}: score = {describe(terms)}; lower is better."
        if get_search(req.method).answer == "function":
            doc = f"[{OFFLINE_LABEL}] {how}."
            code = render(terms, req.target, doc)
            text = f"```python\n{code}```\n"
        else:
            text = f"{{[{OFFLINE_LABEL}] {thought}}}\n\n```python\n{render(terms)}```\n"
        return Proposal(text=text, proposer=self.label, notes=notes)

    def draw(
        self, strategy: str, shown: tuple[Shown, ...], rng: np.random.Generator
    ) -> tuple[tuple[Term, ...], str, tuple[str, ...]]:
        """The terms of an answer, how they were made, notes."""
        parents = [t for t in (read(s.code) for s in shown) if t is not None]
        notes: tuple[str, ...] = ()
        if len(parents) < len(shown):
            notes = (
                f"{len(shown) - len(parents)} shown program(s) not in the offline proposer's "
                "canonical form (e.g. written by an LLM) were ignored",
            )
        if strategy == "best-shot":
            if not parents:
                return random_terms(rng), "new combination", notes
            if len(parents) >= 2 and rng.random() < 0.5:
                return recombine(parents, rng), "recombined the shown versions", notes
            best = list(parents[-1])  # the shown versions are sorted worst to best
            terms = [perturb(t, rng) for t in best]
            if len(terms) == 1 or rng.random() < 0.4:  # one term alone: its weight is moot
                _add(terms, rng)
            elif len(terms) > 2 and rng.random() < 0.2:
                del terms[int(rng.integers(len(terms)))]
            return tuple(terms), "perturbed the best shown version", notes
        if strategy == "I1" or not parents:
            return random_terms(rng), f"{strategy} new combination", notes
        if strategy == "E1":
            avoid = frozenset(t.name for ts in parents for t in ts)
            return random_terms(rng, avoid), "E1 a different form from the parents", notes
        if strategy == "E2":
            return backbone(parents, rng), "E2 the parents' backbone with new components", notes
        if strategy == "M1":
            return modify(parents[0], rng), "M1 modified the parent", notes
        if strategy == "M2":
            return reweight(parents[0], rng), "M2 new parameter settings of the parent", notes
        return simplify(parents[0], rng), "M3 simplified the parent", notes
