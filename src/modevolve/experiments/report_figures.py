"""Figures of a bench report: the data of shared figures (heat maps, fleet state, convergence,
wait distributions) gathered from the runs, and their markdown lines (`figures` draws them)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from modevolve.cities import load_city
from modevolve.experiments import analysis as an
from modevolve.experiments import figures as fg
from modevolve.experiments.benchdir import Bench
from modevolve.experiments.report_cells import SuiteCtx, first_ok
from modevolve.experiments.suites import RunSpec
from modevolve.registry import method_info

#: Heat-map columns: later pickup slots are gathered into the last one ("11+").
HEATMAP_MAX_SLOTS = 12


def heatmap_row(
    ctx: SuiteCtx, by_method: Mapping[str, Sequence[RunSpec]], city: str, scenario: str
) -> fg.HeatmapRow | None:
    """One city's heat maps (origin zone x pickup slot), a panel per method's first successful
    run, labelled with the method and the slots its pickups took."""
    slot = an.HEATMAP_SLOT_S.get(city, 600)
    zones = load_city(city).zone_ids
    panels = []
    for method, specs in by_method.items():
        s = first_ok(ctx.bench, specs)
        if s is None:
            continue
        rec = ctx.bench.records(s)
        assert rec is not None
        done = an.slots_to_finish(rec, slot)
        matrix = an.wait_heatmap(rec, zones, slot, HEATMAP_MAX_SLOTS)
        panels.append((f"{method_info(method).label} ({done} slots)", matrix))
    if not panels:
        return None
    return fg.HeatmapRow(f"{city} {scenario}", tuple(zones), slot, tuple(panels))


def heatmap_figure(
    ctx: SuiteCtx, by_method: Mapping[str, Sequence[RunSpec]], city: str, scenario: str, path: Path
) -> Path | None:
    """One city's wait heat maps on one colour scale (`heatmap_row`)."""
    row = heatmap_row(ctx, by_method, city, scenario)
    if row is None:
        return None
    title = ctx.titled(
        f"{city} {scenario}: mean wait (min) per origin zone and pickup slot ({row.slot_s} s)"
    )
    return fg.plot_heatmaps([row], path, title, HEATMAP_MAX_SLOTS)


def fleet_figure(
    ctx: SuiteCtx, by_method: dict[str, list[RunSpec]], title: str, path: Path
) -> Path | None:
    """Fleet state over time of each method's first successful run."""
    panels = []
    for method, specs in by_method.items():
        s = first_ok(ctx.bench, specs)
        ev = ctx.bench.events(s) if s is not None else None
        if s is None or ev is None:
            continue
        rec = ctx.bench.records(s)
        assert rec is not None
        n = int(ctx.bench.results[s.run_id]["metrics"]["n_vehicles"])
        panels.append((method, *an.fleet_state(rec, ev, n)))
    return fg.plot_fleet(panels, path, title) if panels else None


#: One convergence curve: label, generations, mean of the best mean wait (min) over the group's
#: runs, and the band (lowest, highest run) around it.
Curve = tuple[str, list[float], list[float], list[float], list[float]]


def convergence_lines(
    b: Bench, specs: Sequence[RunSpec], label: Callable[[RunSpec], str]
) -> list[Curve]:
    """Best mean wait per generation, averaged over the successful searches that share a
    `label` (the repetitions of one method or setting), with their min-max band."""
    runs: dict[str, list[list[float]]] = {}
    for s in specs:
        r = b.ok(s)
        if r is None or not r.get("convergence"):
            continue
        runs.setdefault(label(s), []).append(
            [row["best_mean_wait_min"] for row in r["convergence"]]
        )
    curves = []
    for name, values in runs.items():
        n = min(len(v) for v in values)
        z = np.array([v[:n] for v in values], dtype=float)
        k = f"{name} ({len(values)} runs)" if len(values) > 1 else name
        curves.append(
            (k, list(map(float, range(n))), list(z.mean(0)), list(z.min(0)), list(z.max(0)))
        )
    return curves


def convergence_panels(
    b: Bench,
    specs: Sequence[RunSpec],
    scenarios: Sequence[str],
    title: Callable[[str], str],
    label: Callable[[RunSpec], str],
) -> list[tuple[str, list[Curve]]]:
    """One convergence panel per scenario (titled by `title`) that has a search."""
    panels = [
        (title(sc), convergence_lines(b, [s for s in specs if s.scenario == sc], label))
        for sc in scenarios
    ]
    return [(name, lines) for name, lines in panels if lines]


def wait_panels(
    b: Bench,
    group: Mapping[tuple[str, str], Sequence[RunSpec]],
    methods: Sequence[str],
    scenarios: Sequence[str],
    city: str,
) -> list[tuple[str, list[tuple[str, np.ndarray]]]]:
    """Per scenario, the served passengers' waits (min) of each method's runs, pooled."""
    panels = []
    for sc in scenarios:
        groups = []
        for m in methods:
            waits = [an.served_waits_min(r) for s in group[m, sc] if (r := b.records(s))]
            if waits:
                groups.append((m, np.concatenate(waits)))
        if groups:
            panels.append((f"{city} {sc}", groups))
    return panels


def figure_line(name: str, path: Path | None, ctx: SuiteCtx) -> list[str]:
    """The markdown line of a figure (none when it was not drawn)."""
    return [f"![{name}]({ctx.rel(path)})", ""] if path is not None else []
