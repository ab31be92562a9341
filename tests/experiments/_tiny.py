"""Tiny suites (seconds, not minutes) built from the same pieces as the real ones."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from modevolve.experiments.suites import RunSpec, SearchBudget, Suite
from modevolve.prompts import COMPOSITIONS

TINY_SEARCH = SearchBudget(population=2, iterations=1)
TRAIN = RunSpec("ours", "nyc", "P12_C6_T600", 1, search=TINY_SEARCH, proposer="offline")


def _tiny_table(quick: bool, proposer: str) -> list[RunSpec]:
    out = []
    for seed in (1, 2):
        for m in ("default", "greedy", "distance", "no-such-method"):
            out.append(RunSpec(m, "nyc", "P12_C6_T600", seed))
        out.append(
            RunSpec("ours", "nyc", "P12_C6_T600", seed, search=TINY_SEARCH, proposer=proposer)
        )
    src = TRAIN.with_tags(role="train", train="nyc P12")
    out.append(src)
    for seed, group in ((3, "held-out seed"), (4, "held-out size")):
        sc = "P12_C6_T600" if group == "held-out seed" else "P14_C6_T900"
        tags = {"group": group, "train": "nyc P12"}
        out.append(RunSpec("default", "nyc", sc, seed).with_tags(role="reference", **tags))
        out.append(
            RunSpec("transfer", "nyc", sc, seed, source=TRAIN).with_tags(role="transfer", **tags)
        )
    return out


TINY = Suite("tiny", 1, "table", "Tiny table", "A tiny suite for tests.", "same", _tiny_table)


def metrics_by_run(out: Path) -> dict[str, Any]:
    """Every run's deterministic content: status, metrics, search summary, records CSV."""
    res = {}
    for f in sorted((out / "runs").glob("*.json")):
        d = json.loads(f.read_text())
        rec = out / d["files"]["records"] if "records" in d.get("files", {}) else None
        res[d["run_id"]] = (
            d["status"],
            d.get("metrics"),
            {k: v for k, v in (d.get("search") or {}).items()},
            d.get("convergence"),
            rec.read_text() if rec else None,
        )
    return res


def _budget(**kw: Any) -> SearchBudget:
    return replace(TINY_SEARCH, **kw)


def _ours(scenario: str, seed: int, run: int = 0, **kw: Any) -> RunSpec:
    return RunSpec("ours", "nyc", scenario, seed, run, search=_budget(**kw), proposer="offline")


def _kinds() -> list[Suite]:
    comp = [_ours("P12_C6_T600", 1, r, composition=c) for c in COMPOSITIONS for r in (0, 1)]
    query = [_ours("P12_C6_T900", 1, r, loop=lp) for lp in ("open", "closed") for r in (0, 1)]
    grid = [_ours("P12_C6_T600", 1, hmcr=h, par=p) for h in (0.1, 0.9) for p in (0.2, 0.8)]
    temp = [_ours("P12_C6_T600", 1, temperature=t) for t in (0.1, 0.9)]
    heat = [RunSpec(m, "nyc", "P12_C6_T600", 1) for m in ("default", "greedy")]
    heat += [_ours("P12_C6_T600", 1), RunSpec("default", "chicago", "P12_C6_T600", 1)]
    seeds = [RunSpec(m, "nyc", "P12_C6_T600", s) for s in (1, 2) for m in ("default", "greedy")]
    transfer = [s for s in _tiny_table(False, "offline") if s.tag("train")]
    made = []
    for kind, runs in (
        ("composition", comp),
        ("query", query),
        ("grid", grid),
        ("temperature", temp),
        ("heatmap", heat),
        ("seeds", seeds),
        ("transfer", transfer),
    ):
        made.append(
            Suite(f"tiny-{kind}", 1, kind, f"Tiny {kind}", "test", "", lambda q, p, r=runs: r)
        )
    return made


KINDS = _kinds()
