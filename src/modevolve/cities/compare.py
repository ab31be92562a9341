"""Compare two cities (typically one built from trip records against a shipped one).

Why: a rebuilt city should be checked against the paper's matrices before experiments use it. The
comparison uses the zones both cities have; `b` is the reference for relative differences. OD
frequencies are renormalised over the common zones before the total-variation distance
(half the L1 distance; 0 = identical, 1 = disjoint support).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rich.table import Table

from modevolve.cities.city import City, load_city
from modevolve.errors import DataError


def compare_cities(a: City | str | Path, b: City | str | Path, top: int = 5) -> dict[str, Any]:
    """Differences of city `a` from reference `b` on their common zones, as a JSON-ready dict.

    Keys: `a`, `b` (names), `zones` (counts, common ids, ids only in one city), `travel_time`
    (off-diagonal pairs: mean / max absolute difference in seconds, mean signed difference a - b,
    mean / max relative difference |a - b| / b, correlation), `od_frequency` (total-variation
    distance, each city's share of trips within the common zones) and `top_pairs` (each city's
    `top` most frequent pairs with both shares).
    """
    ca = a if isinstance(a, City) else load_city(a)
    cb = b if isinstance(b, City) else load_city(b)
    common = [z for z in ca.zone_ids if z in cb.index]
    if len(common) < 2:
        raise DataError(
            f"cities {ca.name!r} and {cb.name!r} share {len(common)} zones; need at least 2"
        )
    ia = [ca.index[z] for z in common]
    ib = [cb.index[z] for z in common]
    ta, tb = ca.travel_time[np.ix_(ia, ia)], cb.travel_time[np.ix_(ib, ib)]
    fa, fb = ca.od_frequency[np.ix_(ia, ia)], cb.od_frequency[np.ix_(ib, ib)]
    n = len(common)
    off = ~np.eye(n, dtype=bool)
    diff = ta - tb
    absd = np.where(off, np.abs(diff), -1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(off & (tb > 0), np.abs(diff) / tb, np.nan)

    def pair(flat: int) -> str:
        i, j = divmod(int(flat), n)
        return f"{common[i]}->{common[j]}"

    sa, sb = float(fa.sum()), float(fb.sum())
    pa = fa / sa if sa > 0 else fa
    pb = fb / sb if sb > 0 else fb
    with np.errstate(divide="ignore", invalid="ignore"):  # constant matrices: no correlation
        corr = np.corrcoef(ta[off], tb[off])[0, 1] if n > 2 else np.nan
    return {
        "a": ca.name,
        "b": cb.name,
        "zones": {
            "a": ca.n_zones,
            "b": cb.n_zones,
            "common": len(common),
            "common_ids": common,
            "only_a": [z for z in ca.zone_ids if z not in cb.index],
            "only_b": [z for z in cb.zone_ids if z not in ca.index],
        },
        "travel_time": {
            "pairs": int(off.sum()),
            "mean_abs_s": float(np.abs(diff)[off].mean()),
            "max_abs_s": float(absd.max()),
            "max_abs_pair": pair(int(np.argmax(absd))),
            "mean_signed_s": float(diff[off].mean()),
            "mean_rel": _nan_none(np.nanmean(rel)) if np.isfinite(rel).any() else None,
            "max_rel": _nan_none(np.nanmax(rel)) if np.isfinite(rel).any() else None,
            "max_rel_pair": pair(int(np.nanargmax(rel))) if np.isfinite(rel).any() else None,
            "correlation": _nan_none(corr),
            "mean_a_s": float(ta[off].mean()),
            "mean_b_s": float(tb[off].mean()),
        },
        "od_frequency": {
            "tv_distance": float(0.5 * np.abs(pa - pb).sum()) if sa > 0 and sb > 0 else None,
            "share_in_common_a": sa,
            "share_in_common_b": sb,
        },
        "top_pairs": {
            "a": _top(pa, pb, common, top),
            "b": _top(pb, pa, common, top),
        },
    }


def comparison_tables(result: dict[str, Any]) -> list[Table]:
    """Rich tables of a `compare_cities` result: summary, then the top pairs of each city."""
    a, b = result["a"], result["b"]
    z, t, f = result["zones"], result["travel_time"], result["od_frequency"]
    summary = Table(title=f"{a} vs {b} (reference)", show_header=True)
    summary.add_column("measure")
    summary.add_column("value", justify="right")
    rows = [
        ("zones a / b / common", f"{z['a']} / {z['b']} / {z['common']}"),
        ("zones only in a", _ids(z["only_a"])),
        ("zones only in b", _ids(z["only_b"])),
        ("travel time mean a / b (s)", f"{t['mean_a_s']:.1f} / {t['mean_b_s']:.1f}"),
        ("travel time mean |a-b| (s)", f"{t['mean_abs_s']:.1f}"),
        ("travel time max |a-b| (s)", f"{t['max_abs_s']:.1f} ({t['max_abs_pair']})"),
        ("travel time mean a-b (s)", f"{t['mean_signed_s']:+.1f}"),
        ("travel time mean |a-b|/b", _pct(t["mean_rel"])),
        ("travel time max |a-b|/b", f"{_pct(t['max_rel'])} ({t['max_rel_pair']})"),
        ("travel time correlation", _num(t["correlation"])),
        ("OD total-variation distance", _num(f["tv_distance"])),
        (
            "OD share within common zones a / b",
            f"{_pct(f['share_in_common_a'])} / {_pct(f['share_in_common_b'])}",
        ),
    ]
    for row in rows:
        summary.add_row(*row)
    tables = [summary]
    for key, name, other in (("a", a, b), ("b", b, a)):
        top = Table(title=f"top OD pairs of {name}")
        for col in ("pair", f"share {name}", f"share {other}"):
            top.add_column(col, justify="right")
        for p in result["top_pairs"][key]:
            top.add_row(p["pair"], _pct(p["share"]), _pct(p["share_other"]))
        tables.append(top)
    return tables


def _top(p: np.ndarray, q: np.ndarray, ids: list[int], k: int) -> list[dict[str, Any]]:
    n = len(ids)
    order = np.argsort(-p, axis=None, kind="stable")[:k]
    out = []
    for flat in order:
        i, j = divmod(int(flat), n)
        out.append(
            {"pair": f"{ids[i]}->{ids[j]}", "share": float(p[i, j]), "share_other": float(q[i, j])}
        )
    return out


def _nan_none(x: float | np.floating[Any]) -> float | None:
    return float(x) if np.isfinite(x) else None


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.2f}%"


def _num(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f}"


def _ids(ids: list[int]) -> str:
    return ", ".join(map(str, ids[:10])) + (" ..." if len(ids) > 10 else "") if ids else "none"
