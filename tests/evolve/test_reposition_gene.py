"""The repositioning gene of `evolve --reposition evolved`: harmony decisions, the library's
draws, and an LLM proposer writing the gene from the repositioning prompt (checked like any
answer; a refused one leaves the library's gene)."""

from __future__ import annotations

import json

import pytest

from modevolve.evolve import EvolveSettings, StepPlan
from modevolve.evolve.evaluate import Task, evaluate
from modevolve.evolve.reposition_gene import Gene, reposition_gene
from modevolve.objective_code import allowlist as al
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
from modevolve.prompts.reposition import REPOSITION_MARKER
from modevolve.proposers import Proposal, ProposalRequest
from modevolve.proposers.reposition_components import draw, read, render
from modevolve.reposition.objective import check_reposition
from modevolve.scenarios import make_scenario
from modevolve.sim import SimSettings, decision_times

LLM_GENE = (
    "def reposition_cost(self, i, j):\n    return self.distMatrix[i][j] - 30 * self.forecast[j]\n"
)
SETTINGS = EvolveSettings(population=2, iterations=0, seed=0, semantics="online")


@pytest.fixture(scope="module")
def small():
    return make_scenario("nyc", 24, 12, 600, seed=4)


class ScriptedLLM:
    """Answers assignment prompts with the default objective and repositioning prompts with
    `gene`; remembers the repositioning prompts it saw."""

    label = "scripted"

    def __init__(self, gene: str) -> None:
        self.gene = gene
        self.seen: list[str] = []

    def propose(self, req: ProposalRequest) -> Proposal:
        if REPOSITION_MARKER in req.prompt.user:
            self.seen.append(req.prompt.user)
            return Proposal(f"Send taxis where requests are.\n```python\n{self.gene}```\n", "llm")
        answer = {"obj_description": "default", "obj_code": DEFAULT_OBJECTIVE_CODE}
        return Proposal(json.dumps(answer), "llm")


def _task(scenario, gene: Gene) -> Task:
    n = len(decision_times(scenario, SimSettings("online", None)))
    return Task(0, 0, tuple(StepPlan("W1") for _ in range(n)), {}, gene)


def test_the_llm_writes_the_gene_from_the_repositioning_prompt(small) -> None:
    llm = ScriptedLLM(LLM_GENE)
    ind = evaluate(small, _task(small, Gene(render({"travel": 1.0}))), llm, SETTINGS)  # type: ignore[arg-type]
    assert ind.fitness is not None and ind.reposition == LLM_GENE
    assert len(llm.seen) == 1 and "self.forecast[z]" in llm.seen[0]


def test_a_refused_llm_gene_leaves_the_librarys(small) -> None:
    library = render({"travel": 1.0, "forecast": 0.5})
    llm = ScriptedLLM("import os\n" + LLM_GENE)
    ind = evaluate(small, _task(small, Gene(library)), llm, SETTINGS)  # type: ignore[arg-type]
    assert ind.fitness is not None and ind.reposition == library


def test_a_kept_gene_is_not_asked_again(small) -> None:
    llm = ScriptedLLM(LLM_GENE)
    kept = Gene(LLM_GENE.replace("30", "20"), parent=LLM_GENE.replace("30", "20"))
    ind = evaluate(small, _task(small, kept), llm, SETTINGS)  # type: ignore[arg-type]
    assert llm.seen == [] and ind.reposition == kept.code


def test_the_prompt_lists_the_zone_names_and_the_parent(small) -> None:
    fresh, refine = ScriptedLLM(LLM_GENE), ScriptedLLM(LLM_GENE)
    evaluate(small, _task(small, Gene(render({"travel": 1.0}))), fresh, SETTINGS)  # type: ignore[arg-type]
    parent = render({"travel": 1.0, "gap": 0.7})
    adjusted = Gene(render({"travel": 1.0, "gap": 0.9}), parent, adjusted=True)
    evaluate(small, _task(small, adjusted), refine, SETTINGS)  # type: ignore[arg-type]
    for m in al.REPOSITION_MEMBERS:
        assert m.meaning in fresh.seen[0]
    assert "[Parent]" not in fresh.seen[0]
    assert "[Parent]" in refine.seen[0] and parent.strip() in refine.seen[0]


def test_genes_are_deterministic_and_start_from_the_lp_policy() -> None:
    settings = EvolveSettings(population=4, iterations=1, seed=3)
    genes = [reposition_gene([], 0, slot, settings) for slot in range(4)]
    assert genes == [reposition_gene([], 0, slot, settings) for slot in range(4)]
    assert read(genes[0].code) == {"travel": 1.0} and all(g.asks for g in genes)
    assert len({g.code for g in genes}) > 1


def test_every_library_draw_passes_the_checker() -> None:
    import numpy as np

    rng = np.random.default_rng(0)
    for _ in range(30):
        weights = draw(rng)
        code = render(weights)
        assert read(code) == weights and check_reposition(code).ok, code
