"""`modevolve report RUN_DIR` for an evolution: a markdown summary and a convergence plot."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from modevolve.atomic import save_figure, write_text_atomic
from modevolve.errors import ModevolveError
from modevolve.evolve.rundir import ConvergenceRow, RunDir


def plot_convergence(
    rows: Sequence[ConvergenceRow], out: Path, title: str, n_passengers: int | None = None
) -> Path:
    """Best and population-mean fitness per generation, as mean wait per passenger (minutes)
    when `n_passengers` is known (as everywhere else), else as total wait (seconds)."""
    scale = 1.0 / (60.0 * n_passengers) if n_passengers else 1.0

    def value(v: float | None) -> float:
        return v * scale if v is not None else float("nan")

    gens = [int(r["generation"] or 0) for r in rows]
    best = [value(r["best_fitness"]) for r in rows]
    mean = [value(r["mean_fitness"]) for r in rows]
    fig = Figure(figsize=(6, 3.6), dpi=120)
    ax = fig.subplots()
    ax.plot(gens, best, marker="o", label="best")
    ax.plot(gens, mean, marker=".", linestyle="--", label="population mean")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("mean wait (min)" if n_passengers else "total passenger wait (s)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return save_figure(fig, out)


def report_evolution(run_dir: str | Path) -> Path:
    """Write `report.md` and `convergence.png` into an evolution's run directory."""
    rd = RunDir(Path(run_dir))
    if not rd.summary_file.is_file():
        raise ModevolveError(f"{rd.root}: no summary.json (is the run finished? resume it first)")
    rd.read_config()  # a broken config.json is said, not taken as "passengers unknown"
    s = rd.read_summary()
    rows = rd.read_convergence()
    title = f"{s['city']} {s['scenario']}"
    png = plot_convergence(rows, rd.convergence_png, title, rd.passengers())
    ops = " ".join(st.operator for st in rd.read_best().steps)
    lines = [
        f"# Evolution on {s['city']} {s['scenario']}",
        "",
        f"Proposer: **{s['proposer']}**; {s['evaluations']} evaluations; "
        f"{s['queries']} queries ({s['cached_queries']} from cache), {s['tokens']} tokens; "
        f"error rate {100 * s['error_rate']:.1f}%; {s['wall_s']:.1f} s.",
        "",
        "| objective | mean wait (min) |",
        "|---|---|",
        f"| best evolved (individual {s['best_individual']}) | {s['best_mean_wait_min']:.3f} |",
        f"| default (distance x temporal x utilization) | {s['default_mean_wait_min']:.3f} |",
        f"| first-job-wait (manual yardstick) | {s['first_job_wait_mean_wait_min']:.3f} |",
        "",
        f"Best individual's operators per step: {ops}. Its objectives: `best/steps/`.",
        "",
        "| generation | best fitness (s) | mean fitness (s) | queries | errors |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        mean = r["mean_fitness"] if r["mean_fitness"] is not None else float("nan")
        lines.append(
            f"| {_int(r['generation'])} | {_text(r['best_fitness'])} | {mean:.1f} | "
            f"{_int(r['queries'])} | {_int(r['errors'])} |"
        )
    if s.get("errors_by_kind"):
        lines += [
            "",
            "Errors by kind: " + ", ".join(f"{k} {v}" for k, v in s["errors_by_kind"].items()),
        ]
    lines += ["", f"![convergence]({png.name})", ""]
    write_text_atomic(rd.report_md, "\n".join(lines))
    return rd.report_md


def _int(v: float | None) -> str:
    """A count as the CSV holds it."""
    return "" if v is None else str(int(v))


def _text(v: float | None) -> str:
    """A fitness (always a float) as the CSV holds it."""
    return "" if v is None else str(v)
