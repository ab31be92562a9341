"""Individuals of the prompt population: per step the operator, parent, prompt, answer, verdict and
objective used, plus the run's fitness (total passenger wait in seconds; lower is better)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from modevolve.atomic import write_json_atomic  # noqa: F401 (re-exported)

#: The `StepRecord.error_kind` of a query the proposer gave no answer to (no connection, an HTTP
#: error, a malformed or empty reply); the other kinds are the checker's (`Verdict.error_kind`).
NO_ANSWER = "llm"


@dataclass(frozen=True)
class StepRecord:
    """One decision step of an individual's simulation."""

    step: int
    time: int
    operator: str
    parent: int | None
    queried: bool
    prompt_blocks: tuple[str, ...] = ()
    messages: tuple[dict[str, str], ...] = ()
    answer: str = ""
    proposer: str = ""
    ok: bool = False
    error_kind: str | None = None
    message: str = ""
    objective_code: str | None = None
    description: str = ""
    fallback: bool = True
    prompt_tokens: int = 0
    completion_tokens: int = 0
    latency_s: float = 0.0
    cached: bool = False

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StepRecord:
        d = dict(d)
        d["prompt_blocks"] = tuple(d.get("prompt_blocks", ()))
        d["messages"] = tuple(d.get("messages", ()))
        return cls(**d)


#: What `Individual.slim` resets to the defaults of a step: its prompt and answer, and its costs.
_SLIM_RESET: tuple[str, ...] = ("prompt_blocks", "messages", "answer", "proposer")
_SLIM_RESET += ("prompt_tokens", "completion_tokens", "latency_s", "cached")


@dataclass(frozen=True)
class InstanceScore:
    """An individual's run on one instance of a set (`modevolve.instance_sets`): its scenario
    seed, total wait (s; None when the run broke), mean wait (min) and what its queries cost."""

    scenario_seed: int
    fitness: float | None
    mean_wait_min: float | None
    queries: int = 0
    llm_calls: int = 0
    tokens: int = 0
    errors: int = 0
    cached: int = 0


def count_llm_calls(steps: tuple[StepRecord, ...], offline_label: str) -> int:
    """The steps' queries that reached an LLM (not answered from the cache nor offline)."""
    return sum(1 for s in steps if s.queried and not s.cached and s.proposer != offline_label)


@dataclass(frozen=True)
class Individual:
    """An evaluated individual. `fitness` is None when its run failed (it then ranks last)."""

    id: int
    generation: int
    fitness: float | None
    mean_wait_min: float | None
    steps: tuple[StepRecord, ...]
    error: str | None = None
    wall_s: float = 0.0
    waits: tuple[int, ...] = field(default=(), repr=False)
    #: The repositioning objective of `evolve --reposition evolved` (None: no repositioning).
    reposition: str | None = None
    #: Per training instance (a run with `--train-seeds`; empty otherwise): `fitness` is then the
    #: mean of their total waits, `steps` and `waits` those of the first instance.
    instances: tuple[InstanceScore, ...] = ()

    def sort_key(self) -> tuple[int, float, int]:
        return (0, self.fitness, self.id) if self.fitness is not None else (1, 0.0, self.id)

    @property
    def n_queries(self) -> int:
        """Its queries (on every training instance when it has them)."""
        if self.instances:
            return sum(i.queries for i in self.instances)
        return sum(s.queried for s in self.steps)

    @property
    def n_errors(self) -> int:
        if self.instances:
            return sum(i.errors for i in self.instances)
        return sum(s.queried and not s.ok for s in self.steps)

    @property
    def n_cached(self) -> int:
        """Its queries answered from the reply cache."""
        if self.instances:
            return sum(i.cached for i in self.instances)
        return sum(s.queried and s.cached for s in self.steps)

    @property
    def tokens(self) -> int:
        if self.instances:
            return sum(i.tokens for i in self.instances)
        return sum(s.prompt_tokens + s.completion_tokens for s in self.steps)

    def llm_calls(self, offline_label: str) -> int:
        """Its queries that reached an LLM (on every training instance when it has them)."""
        if self.instances:
            return sum(i.llm_calls for i in self.instances)
        return count_llm_calls(self.steps, offline_label)

    def objective_at(self, step: int) -> tuple[str, str] | None:
        """TokenSelect: the valid objective (code, description) used at `step`, else the nearest
        valid one at an earlier step, else at a later one; None if every step fell back."""
        valid = [s for s in self.steps if s.ok and s.objective_code]
        if not valid:
            return None
        before = [s for s in valid if s.step <= step]
        s = before[-1] if before else valid[0]
        return s.objective_code or "", s.description

    def slim(self) -> Individual:
        """What a child needs of its parent (TokenSelect): per-step objectives, verdicts and
        fitness."""
        reset: dict[str, Any] = {
            f.name: f.default for f in fields(StepRecord) if f.name in _SLIM_RESET
        }
        steps = tuple(replace(s, **reset) for s in self.steps)
        return replace(self, steps=steps, waits=())

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if d["reposition"] is None:  # a run without repositioning writes what it always did
            del d["reposition"]
        if not self.instances:  # a run without instance sets writes what it always wrote
            del d["instances"]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Individual:
        d = dict(d)
        d["steps"] = tuple(StepRecord.from_dict(s) for s in d.get("steps", ()))
        d["waits"] = tuple(d.get("waits", ()))
        d["instances"] = tuple(InstanceScore(**x) for x in d.get("instances", ()))
        return cls(**d)
