"""The repositioning gene of `evolve --reposition evolved` (issue 24): beside its per-step
assignment objectives, each individual carries one repositioning objective
(`def reposition_cost(self, i, j):`) used at every decision of its run.

Harmony search on the gene, with the run's HMCR, PAR and selection: generation 0 draws fresh
combinations from the offline library (`proposers.reposition_components`), slot 0 the plain
travel time (exactly the `lp` policy); later, with probability HMCR the gene is taken from an
elite parent (memory consideration) and with probability PAR its weights are perturbed
log-normally (pitch adjustment); otherwise it is drawn fresh. The draws come from a generator
seeded by (seed, generation, slot, 24), apart from the assignment plan's.
"""

from __future__ import annotations

from collections.abc import Sequence

from modevolve.evolve.harmony import rng_for, select_parent
from modevolve.evolve.individual import Individual
from modevolve.evolve.settings import EvolveSettings
from modevolve.proposers.reposition_components import draw, perturb, read, render

#: The values of `evolve --reposition`.
EVOLVE_REPOSITIONS = ("none", "evolved")
_STREAM = 24


def reposition_gene(
    population: Sequence[Individual], generation: int, slot: int, settings: EvolveSettings
) -> str:
    """The repositioning objective of the individual in `slot` of `generation`."""
    rng = rng_for(settings.seed, generation, slot, _STREAM)
    if generation == 0:
        return render({"travel": 1.0} if slot == 0 else draw(rng))
    pool = [p for p in population if p.reposition is not None]
    if rng.random() > settings.hmcr:
        return render(draw(rng))
    parent = select_parent(pool, rng, settings.selection)
    if parent is None or parent.reposition is None:
        return render(draw(rng))
    weights = read(parent.reposition)
    if weights is not None and rng.random() < settings.par:
        return render(perturb(weights, rng))
    return parent.reposition
