"""The offline proposer's repositioning components (issue 24): weighted terms of a
`def reposition_cost(self, i, j):` objective, rendered as text and read back.

A term is one named cost of moving an idle taxi from zone i to zone j. The library draws a
combination (always with the travel time, so a move is never free of its empty driving) and
perturbs weights log-normally; harmony search keeps a repositioning gene per individual
(`evolve.reposition_gene`). The text goes through the same checker and interpreter as any
LLM-written repositioning objective.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

#: Sigma of the log-normal weight perturbation (pitch adjustment).
WEIGHT_SIGMA = 0.5


@dataclass(frozen=True, slots=True)
class RepositionTerm:
    """One cost term: its `name`, its expression (over `tt`, the travel time, i, j and self)
    and a note."""

    name: str
    expr: str
    note: str


TERMS: tuple[RepositionTerm, ...] = (
    RepositionTerm("travel", "tt", "empty driving time of the move (s)"),
    RepositionTerm(
        "forecast", "-60 * self.forecast[j]", "forecast-weighted: a minute per expected request"
    ),
    RepositionTerm(
        "gap",
        "-60 * (self.target[j] - self.supply[j])",
        "a minute per taxi the target zone is short",
    ),
    RepositionTerm(
        "freed", "60 * self.freed[j]", "lookahead supply: drop-offs will refill the target zone"
    ),
    RepositionTerm(
        "source", "60 * self.forecast[i]", "keep taxis where requests are expected as well"
    ),
    RepositionTerm(
        "long",
        "tt * tt / self.window",
        "travel-time penalised: long moves cost more than their time",
    ),
)
BY_NAME = {t.name: t for t in TERMS}
_WEIGHT = re.compile(r"([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?) \* (\w+)")


def render(weights: dict[str, float]) -> str:
    """The objective text of `weights` (term name -> weight), terms in library order."""
    used = [t for t in TERMS if t.name in weights]
    lines = ["def reposition_cost(self, i, j):", "    tt = self.distMatrix[i][j]"]
    lines += [f"    {t.name} = {t.expr}  # {t.note}" for t in used]
    total = " + ".join(f"{_fmt(weights[t.name])} * {t.name}" for t in used)
    lines.append(f"    return {total}")
    return "\n".join(lines) + "\n"


def read(code: str) -> dict[str, float] | None:
    """The weights of a text `render` wrote (None for any other text)."""
    last = code.strip().split("\n")[-1].strip()
    if not last.startswith("return "):
        return None
    got = {name: float(w) for w, name in _WEIGHT.findall(last) if name in BY_NAME}
    return got or None


def draw(rng: np.random.Generator) -> dict[str, float]:
    """A fresh combination: the travel time and one to three other terms, weights in [0.25, 2]."""
    others = [t.name for t in TERMS if t.name != "travel"]
    k = int(rng.integers(1, 4))
    picked = [others[int(x)] for x in rng.choice(len(others), size=k, replace=False)]
    out = {"travel": 1.0}
    for name in sorted(picked, key=lambda n: [t.name for t in TERMS].index(n)):
        out[name] = _round(float(rng.uniform(0.25, 2.0)))
    return out


def perturb(weights: dict[str, float], rng: np.random.Generator) -> dict[str, float]:
    """Pitch adjustment: every weight times exp(N(0, sigma)), the travel weight kept at 1."""
    return {
        n: 1.0 if n == "travel" else _round(w * math.exp(float(rng.normal(0.0, WEIGHT_SIGMA))))
        for n, w in weights.items()
    }


def _round(w: float) -> float:
    return float(f"{w:.3g}")


def _fmt(w: float) -> str:
    return f"{w:g}"
