"""`modevolve report RUN_DIR` for an evolution: a markdown summary and a convergence plot."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from modevolve.errors import ModevolveError


def plot_convergence(
    rows: list[dict[str, str]], out: Path, title: str, n_passengers: int | None = None
) -> Path:
    """Best and population-mean fitness per generation, as mean wait per passenger (minutes)
    when `n_passengers` is known (as everywhere else), else as total wait (seconds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    scale = 1.0 / (60.0 * n_passengers) if n_passengers else 1.0

    def value(text: str) -> float:
        return float(text) * scale if text else float("nan")

    gens = [int(r["generation"]) for r in rows]
    best = [value(r["best_fitness"]) for r in rows]
    mean = [value(r["mean_fitness"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=120)
    ax.plot(gens, best, marker="o", label="best")
    ax.plot(gens, mean, marker=".", linestyle="--", label="population mean")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("mean wait (min)" if n_passengers else "total passenger wait (s)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def _passengers(run_dir: Path) -> int | None:
    """The scenario's number of passengers, from the run's config.json."""
    try:
        cfg = json.loads((run_dir / "config.json").read_text(encoding="utf-8"))
        n = int(cfg["scenario"]["passengers"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return n if n > 0 else None


def report_evolution(run_dir: str | Path) -> Path:
    """Write `report.md` and `convergence.png` into an evolution's run directory."""
    run_dir = Path(run_dir)
    summary_file = run_dir / "summary.json"
    if not summary_file.is_file():
        raise ModevolveError(f"{run_dir}: no summary.json (is the run finished? resume it first)")
    s = json.loads(summary_file.read_text(encoding="utf-8"))
    with (run_dir / "convergence.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    png = plot_convergence(
        rows, run_dir / "convergence.png", f"{s['city']} {s['scenario']}", _passengers(run_dir)
    )
    best = json.loads((run_dir / "best" / "individual.json").read_text(encoding="utf-8"))
    ops = " ".join(st["operator"] for st in best["steps"])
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
        mean = float(r["mean_fitness"]) if r["mean_fitness"] else float("nan")
        lines.append(
            f"| {r['generation']} | {r['best_fitness']} | {mean:.1f} | {r['queries']} | "
            f"{r['errors']} |"
        )
    if s.get("errors_by_kind"):
        lines += [
            "",
            "Errors by kind: " + ", ".join(f"{k} {v}" for k, v in s["errors_by_kind"].items()),
        ]
    lines += ["", f"![convergence]({png.name})", ""]
    out = run_dir / "report.md"
    out.write_text("\n".join(lines), encoding="utf-8")
    return out
