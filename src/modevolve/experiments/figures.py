"""Matplotlib (Agg) figures of the bench report; every function writes one PNG and returns it."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, MaxNLocator, NullLocator, ScalarFormatter

from modevolve.atomic import save_figure


def _subplots(
    rows: int, cols: int, *, figsize: tuple[float, float], dpi: int = 110, **kw: Any
) -> tuple[Figure, Any]:
    """A figure and its grid of axes (`Figure.subplots` keywords), drawn by Agg: no pyplot,
    so no global figure state and no backend to choose."""
    layout = kw.pop("layout", None)
    fig = Figure(figsize=figsize, dpi=dpi, layout=layout)
    return fig, fig.subplots(rows, cols, **kw)


#: The least range (min) of a colour scale of mean waits: differences below it (search noise of
#: 0.01-0.1 min) stay one colour instead of becoming a gradient.
MIN_COLOUR_SPAN = 0.5


def colour_limits(values: np.ndarray, min_span: float = MIN_COLOUR_SPAN) -> tuple[float, float]:
    """(vmin, vmax) of a colour scale over the finite `values`, widened about their middle to
    at least `min_span`."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if not finite.size:
        return 0.0, min_span
    lo, hi = float(finite.min()), float(finite.max())
    if hi - lo < min_span:
        mid = (lo + hi) / 2
        lo, hi = mid - min_span / 2, mid + min_span / 2
    return lo, hi


#: Line styles and markers that tell curves apart where they run close or on top of each other.
_STYLES = ("-", "--", "-.", ":")
_MARKERS = ("o", "s", "^", "D", "v", "x")


def merge_identical(
    lines: Sequence[tuple[str, Sequence[float], Sequence[float], *tuple[Any, ...]]],
) -> list[tuple[str, Sequence[float], Sequence[float], *tuple[Any, ...]]]:
    """`lines` with curves of identical points drawn once, labelled by all of theirs (one a
    line) and ``(identical curves)``: overprinted curves would show one colour for several."""
    groups: dict[tuple[tuple[float, ...], tuple[float, ...]], list[int]] = {}
    for k, (_, x, y, *_rest) in enumerate(lines):
        groups.setdefault((tuple(map(float, x)), tuple(map(float, y))), []).append(k)
    out = []
    for members in groups.values():
        first = lines[members[0]]
        if len(members) == 1:
            out.append(first)
            continue
        label = "\n= ".join(lines[k][0] for k in members) + "\n(identical curves)"
        out.append((label, *first[1:]))
    return out


def _grid(n: int, max_cols: int = 4) -> tuple[int, int]:
    cols = max(1, min(max_cols, n))
    return math.ceil(n / cols), cols


@dataclass(frozen=True)
class HeatmapRow:
    """The heat maps of one city and scenario: a (label, zone x slot matrix) panel per method."""

    title: str
    zone_ids: tuple[int, ...]
    slot_s: int
    panels: tuple[tuple[str, np.ndarray], ...]


def plot_heatmaps(
    rows: Sequence[HeatmapRow],
    path: Path,
    title: str,
    max_slots: int | None = None,
    max_cols: int = 5,
) -> Path:
    """Mean wait (min) per origin zone (rows) and pickup slot (columns), one panel per method,
    the methods of a city side by side (wrapped after `max_cols`), every city on one shared
    colour scale (the paper's spatiotemporal figures, as matrices)."""
    n_slots = max(m.shape[1] for r in rows for _, m in r.panels)
    finite = np.concatenate([m[np.isfinite(m)] for r in rows for _, m in r.panels])
    # One scale, clipped at the 95th percentile so one bad method does not wash out the rest,
    # and at least MIN_COLOUR_SPAN wide.
    vmax = float(np.percentile(finite, 95)) if finite.size else 1.0
    vmax = max(vmax, MIN_COLOUR_SPAN)
    cols = min(max_cols, max(len(r.panels) for r in rows))
    layout = [(r, r.panels[k : k + cols]) for r in rows for k in range(0, len(r.panels), cols)]
    fig, axes = _subplots(
        len(layout),
        cols,
        figsize=(1.2 + cols * (0.9 + 0.22 * n_slots), 0.9 + len(layout) * 3.6),
        dpi=110,
        squeeze=False,
        layout="constrained",
    )
    cmap = colormaps["YlOrRd"].with_extremes(bad="#eeeeee")
    image = None
    for i, (row, panels) in enumerate(layout):
        for j, ax in enumerate(axes[i]):
            if j >= len(panels):
                ax.axis("off")
                continue
            label, m = panels[j]
            full = np.full((len(row.zone_ids), n_slots), np.nan)
            full[:, : m.shape[1]] = m
            image = ax.imshow(
                np.ma.masked_invalid(full), aspect="auto", cmap=cmap, vmin=0, vmax=vmax
            )
            ax.set_title(f"{row.title}\n{textwrap.fill(label, 28)}", fontsize=8)
            ax.set_xticks(range(n_slots))
            ticks = [str(s) for s in range(n_slots)]
            if max_slots is not None and n_slots == max_slots:
                ticks[-1] += "+"
            ax.set_xticklabels(ticks, fontsize=6)
            ax.set_yticks(range(len(row.zone_ids)))
            ax.set_yticklabels([str(z) for z in row.zone_ids], fontsize=6)
            ax.set_xlabel(f"pickup slot ({row.slot_s} s)", fontsize=7)
            if j == 0:
                ax.set_ylabel("origin zone", fontsize=8)
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.6, label="mean wait (min)", extend="max")
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    return save_figure(fig, path)


#: Tick values of the waits axis (minutes); symlog's own ticks overlap near zero.
_WAIT_TICKS = (0, 1, 2, 5, 10, 20, 30, 60, 120, 240, 480)


def plot_wait_distributions(
    panels: Sequence[tuple[str, Sequence[tuple[str, np.ndarray]]]], path: Path, title: str
) -> Path:
    """Box plots of the passengers' waits (min) per method, one panel per scenario: median line,
    mean diamond, on a symlog axis from 0 (waits are never negative)."""

    n_methods = max((len(g) for _, g in panels), default=1)
    panel_w = min(6.5, max(3.0, 1.0 + 0.32 * n_methods))
    rows, cols = _grid(len(panels), max(1, int(19.5 // panel_w)))
    fig, axes = _subplots(rows, cols, figsize=(cols * panel_w, rows * 3.6), dpi=110, squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(panels):
            ax.axis("off")
            continue
        name, groups = panels[k]
        data = [w if w.size else np.array([np.nan]) for _, w in groups]
        ax.boxplot(
            data,
            showfliers=True,
            flierprops={"markersize": 2},
            showmeans=True,
            meanprops={"marker": "D", "markersize": 3, "markerfacecolor": "#1f77b4"},
        )
        ax.set_xticks(range(1, len(groups) + 1))
        ax.set_xticklabels([g for g, _ in groups], rotation=60, ha="right", fontsize=7)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("wait (min, symlog)", fontsize=8)
        ax.set_yscale("symlog", linthresh=2, linscale=0.6)
        top = max((float(np.nanmax(d)) for d in data if np.isfinite(d).any()), default=1.0)
        ax.set_ylim(bottom=0, top=max(top * 1.15, 1.0))
        ax.yaxis.set_major_locator(FixedLocator([t for t in _WAIT_TICKS if t <= top * 1.05]))
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_locator(NullLocator())
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    return save_figure(fig, path)


def plot_fleet(
    panels: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    path: Path,
    title: str,
) -> Path:
    """Stacked occupied / empty / idle taxi counts over time, one panel per method."""
    rows, cols = _grid(len(panels), 3)
    fig, axes = _subplots(
        rows, cols, figsize=(cols * 4.2, rows * 2.8), dpi=110, squeeze=False, sharey=True
    )
    for k, ax in enumerate(axes.flat):
        if k >= len(panels):
            ax.axis("off")
            continue
        label, t, occ, empty, idle = panels[k]
        ax.stackplot(
            t / 60.0,
            occ,
            empty,
            idle,
            labels=("occupied", "empty (to pickup)", "idle"),
            colors=("#d62728", "#ff7f0e", "#c7c7c7"),
        )
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("time (min)", fontsize=8)
        if k % cols == 0:
            ax.set_ylabel("taxis", fontsize=8)
    axes.flat[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return save_figure(fig, path)


def plot_curves(
    panels: Sequence[
        tuple[str, Sequence[tuple[str, Sequence[float], Sequence[float], *tuple[Any, ...]]]]
    ],
    path: Path,
    title: str,
    xlabel: str = "generation",
    ylabel: str = "best mean wait (min)",
) -> Path:
    """Line plots (e.g. convergence: best mean wait per generation), one panel per group; a line
    given as (label, x, y, low, high) is drawn with its band (e.g. the runs' min-max). Each line
    of a panel has its own line style and marker; identical lines are drawn once with their
    labels joined (`merge_identical`)."""

    rows, cols = _grid(len(panels), 3)
    fig, axes = _subplots(rows, cols, figsize=(cols * 4.4, rows * 3.2), dpi=110, squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(panels):
            ax.axis("off")
            continue
        name, lines = panels[k]
        lines = merge_identical(lines)
        for j, (label, x, y, *band) in enumerate(lines):
            (line,) = ax.plot(
                list(x),
                list(y),
                linestyle=_STYLES[j % len(_STYLES)],
                marker=_MARKERS[j % len(_MARKERS)],
                markersize=4 if len(x) <= 12 else 2.5,
                markevery=max(1, len(x) // 12),
                label=label,
            )
            if len(band) == 2:
                ax.fill_between(list(x), band[0], band[1], color=line.get_color(), alpha=0.15)
        if lines and all(float(v).is_integer() for _, x, *_ in lines for v in x):
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations, not 0.5
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if lines:
            ax.legend(fontsize=6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_grid(
    matrices: Sequence[tuple[str, np.ndarray]],
    rows_values: Sequence[float],
    cols_values: Sequence[float],
    path: Path,
    title: str,
    labels: tuple[str, str] = ("HMCR", "PAR"),
) -> Path:
    """Annotated heat maps of a 2-parameter grid (e.g. HMCR x PAR: best and mean cost);
    `labels` names the rows' and the columns' parameter. Each colour scale spans at least
    `MIN_COLOUR_SPAN` min (its range is in the panel's title)."""
    row_label, col_label = labels
    fig, axes = _subplots(1, len(matrices), figsize=(4.2 * len(matrices), 3.6), dpi=110)
    axes = np.atleast_1d(axes)
    for ax, (name, m) in zip(axes, matrices, strict=True):
        vmin, vmax = colour_limits(m)
        im = ax.imshow(m, cmap="viridis_r", origin="lower", vmin=vmin, vmax=vmax)
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                if np.isfinite(m[i, j]):
                    ax.text(j, i, f"{m[i, j]:.2f}", ha="center", va="center", color="w", fontsize=8)
        name = f"{name}\n{_range_text(m)}"
        ax.set_xticks(range(len(cols_values)))
        ax.set_xticklabels([str(v) for v in cols_values])
        ax.set_yticks(range(len(rows_values)))
        ax.set_yticklabels([str(v) for v in rows_values])
        ax.set_xlabel(col_label)
        ax.set_ylabel(row_label)
        ax.set_title(name, fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8, label="mean wait (min)", format="%.2f")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def _range_text(m: np.ndarray) -> str:
    """The values' range, for a panel title: what the colours span at most."""
    finite = m[np.isfinite(m)]
    if not finite.size:
        return "no values"
    lo, hi = float(finite.min()), float(finite.max())
    return f"values {lo:.2f}-{hi:.2f} min (range {hi - lo:.2f}; scale >= {MIN_COLOUR_SPAN} min)"


def plot_landscape(
    panels: Sequence[tuple[str, Sequence[float], Sequence[float], np.ndarray]],
    path: Path,
    title: str,
) -> Path:
    """Filled contours of the best mean wait over iterations (x) and temperatures (y), on a
    colour scale at least `MIN_COLOUR_SPAN` min wide (the values' range is in each title)."""
    fig, axes = _subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), dpi=110)
    axes = np.atleast_1d(axes)
    for ax, (name, x, y, z) in zip(axes, panels, strict=True):
        vmin, vmax = colour_limits(z)
        if z.shape[0] >= 2 and z.shape[1] >= 2 and np.isfinite(z).all():
            levels = np.linspace(vmin, vmax, 13)
            cs = ax.contourf(list(x), list(y), z, levels=levels, cmap="viridis_r")
            fig.colorbar(cs, ax=ax, shrink=0.8, label="best mean wait (min)", format="%.2f")
        else:
            im = ax.imshow(z, aspect="auto", origin="lower", cmap="viridis_r", vmin=vmin, vmax=vmax)
            fig.colorbar(im, ax=ax, shrink=0.8, label="best mean wait (min)", format="%.2f")
        name = f"{name}\n{_range_text(z)}"
        ax.set_yticks(list(y) if z.shape[0] >= 2 else [0])
        ax.set_xlabel("iteration")
        ax.set_ylabel("temperature")
        ax.set_title(name, fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
