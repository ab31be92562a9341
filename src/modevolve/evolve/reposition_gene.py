"""The repositioning gene of `evolve --reposition evolved` (issue 24): beside its per-step
assignment objectives, each individual carries one repositioning objective
(`def reposition_cost(self, i, j):`) used at every decision of its run.

Harmony search on the gene, with the run's HMCR, PAR and selection: generation 0 draws fresh
combinations from the offline library (`proposers.reposition_components`), slot 0 the plain
travel time (exactly the `lp` policy); later, with probability HMCR the gene is taken from an
elite parent (memory consideration) and with probability PAR its weights are perturbed
log-normally (pitch adjustment); otherwise it is drawn fresh. The draws come from a generator
seeded by (seed, generation, slot, 24), apart from the assignment plan's. With an LLM
proposer the fresh and adjusted genes are written by the LLM (`AskedGene`), the library's draw
being the fallback.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from modevolve.evolve.harmony import rng_for, select_parent
from modevolve.evolve.individual import Individual
from modevolve.evolve.settings import EvolveSettings
from modevolve.objective_code import ObjectiveCodeError, Verdict
from modevolve.prompts.reposition import build_reposition_prompt
from modevolve.proposers import ObjectiveProposer, ProposalRequest
from modevolve.proposers.reposition_components import draw, perturb, read, render
from modevolve.reposition.forecast import DemandForecast
from modevolve.reposition.objective import ObjectiveRebalancing, parse_reposition
from modevolve.sim.state import PlanningState

#: The values of `evolve --reposition`.
EVOLVE_REPOSITIONS = ("none", "evolved")
_STREAM = 24


@dataclass(frozen=True, slots=True)
class Gene:
    """An individual's repositioning objective (`code`, the library's), and how it came:
    `fresh` (a random draw), or from `parent` (its code) kept or pitch-adjusted (`adjusted`).
    An LLM proposer is asked to write the fresh and adjusted ones (`AskedGene`)."""

    code: str
    parent: str | None = None
    adjusted: bool = False

    @property
    def asks(self) -> bool:
        return self.parent is None or self.adjusted


def reposition_gene(
    population: Sequence[Individual], generation: int, slot: int, settings: EvolveSettings
) -> Gene:
    """The repositioning objective of the individual in `slot` of `generation`."""
    rng = rng_for(settings.seed, generation, slot, _STREAM)
    if generation == 0:
        return Gene(render({"travel": 1.0} if slot == 0 else draw(rng)))
    pool = [p for p in population if p.reposition is not None]
    if rng.random() > settings.hmcr:
        return Gene(render(draw(rng)))
    parent = select_parent(pool, rng, settings.selection)
    if parent is None or parent.reposition is None:
        return Gene(render(draw(rng)))
    weights = read(parent.reposition)
    if weights is not None and rng.random() < settings.par:
        return Gene(render(perturb(weights, rng)), parent.reposition, adjusted=True)
    if weights is None and rng.random() < settings.par:  # an LLM's gene: the LLM refines it
        return Gene(parent.reposition, parent.reposition, adjusted=True)
    return Gene(parent.reposition, parent.reposition)


class AskedGene:
    """The repositioning policy of one individual's run. At its first decision (step 0, before
    any move) it settles the objective: an LLM `proposer` (any but the offline library) writes
    it from the repositioning prompt (`prompts.reposition`; the parent's code to refine for an
    adjusted gene), checked like any answer; a refused or missing answer, or no proposer,
    leaves the library's `gene.code`. `code` is then what the run used, `verdict` the LLM
    answer's (None when not asked)."""

    name = "evolved"

    def __init__(
        self, gene: Gene, proposer: ObjectiveProposer | None, individual: int, seed: int
    ) -> None:
        self.gene, self.proposer, self.individual, self.seed = gene, proposer, individual, seed
        self.code = gene.code
        self.verdict: Verdict | None = None
        self._policy: ObjectiveRebalancing | None = None

    def _settle(self, state: PlanningState) -> ObjectiveRebalancing:
        if self.proposer is not None and self.gene.asks:
            parent = self.gene.parent if self.gene.adjusted else None
            prompt = build_reposition_prompt(state, parent)
            req = ProposalRequest(
                prompt=prompt,
                state=state,
                operator=prompt.operator,
                parent=None,
                individual=self.individual,
                step=state.step,
                sample=self.individual,
                rng_seed=int(np.random.SeedSequence([self.seed, self.individual, _STREAM])
                             .generate_state(1)[0]),
            )  # fmt: skip
            answer = self.proposer.propose(req)
            try:
                if answer.error:
                    raise ObjectiveCodeError.of("extraction", f"no answer: {answer.error}")
                self.code = parse_reposition(answer.text).code
                self.verdict = Verdict.success()
            except ObjectiveCodeError as e:
                self.verdict = e.verdict
        return ObjectiveRebalancing(parse_reposition(self.code), name=self.name)

    def moves(
        self, state: PlanningState, forecast: DemandForecast, routed: Collection[int]
    ) -> dict[int, int]:
        if self._policy is None:
            self._policy = self._settle(state)
        return self._policy.moves(state, forecast, routed)
