"""The final step of the vectorising compiler: a fully reduced form (see `vectorize_values.py`)
as the step's `CanonicalObjective`: dense linear coefficients, load terms and sparse pairs."""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from modevolve.objective_code.canonical import (
    MAX_PAIRS,
    CanonicalObjective,
    CanonicalTooLarge,
    LoadTerm,
    too_many_pairs,
)
from modevolve.objective_code.vectorize_values import (
    Arr,
    Atom,
    Form,
    Lin,
    LoadAtom,
    NotVectorizable,
    PairAtom,
    Quad,
    Space,
    Val,
    atom_dims,
    dims_of,
    expand,
    free_dims,
    full,
    is_identity,
    make,
    quad,
    same,
    scale_form,
    union,
)


def to_canonical(
    space: Space, value: Val | Form, sign: float, notes: tuple[str, ...]
) -> CanonicalObjective:
    """The final (fully reduced) objective, times `sign` (-1 for a maximised one)."""
    nv, npas = space.n_taxis, space.n_passengers
    linear = np.zeros((nv, npas))
    if type(value) not in (Lin, Quad):
        const = float(cast(Val, value))
        return _finish(nv, npas, const * sign, linear, (), None, notes)
    q = quad(scale_form(space, value, sign) if sign != 1.0 else value)
    if free_dims(q):
        raise NotVectorizable("the objective depends on a loop variable")
    const = float(q.lin.const)
    flat = linear.reshape(-1)
    square_w = np.zeros(nv)
    others: list[LoadAtom] = []
    pair_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    atoms: list[Atom] = list(q.lin.atoms)
    unique_parts = True
    for pa in q.pairs:
        done = _pair_as_load(space, pa, atoms, square_w)
        if done is False:
            pair_parts.append(_pair_flat(space, pa, flat, npas))
            unique_parts = False
        elif done is not True:
            pair_parts.append(done[:3])
            unique_parts = unique_parts and done[3]
    for atom in atoms:
        _add_linear(space, atom, linear, flat, npas)
    for la in q.loads:
        if la.op == "square":
            dims = atom_dims(la)
            w = full(space, la.weight, dims).reshape(-1)
            t = full(space, la.t, dims).reshape(-1)
            square_w += np.bincount(t, weights=w, minlength=nv)
        else:
            others.append(la)
    loads: list[LoadTerm] = []
    if np.any(square_w != 0):
        loads.append(LoadTerm("square", square_w, ((np.ones(nv), np.zeros(nv)),)))
    for la in others:
        loads.extend(_load_terms(space, la))
    pairs = None
    if pair_parts:
        if len(pair_parts) == 1 and unique_parts:
            pairs = pair_parts[0] if len(pair_parts[0][2]) else None
        else:
            pairs = _merge_pairs(pair_parts, nv * npas)
        if pairs is not None and len(pairs[2]) > MAX_PAIRS:
            raise CanonicalTooLarge(too_many_pairs(len(pairs[2])))
    return _finish(nv, npas, const, linear, tuple(loads), pairs, notes)


def _finish(
    nv: int,
    npas: int,
    const: float,
    linear: np.ndarray,
    loads: tuple[LoadTerm, ...],
    pairs: Any,
    notes: tuple[str, ...],
) -> CanonicalObjective:
    arrays = [linear, np.asarray(const)]
    for t in loads:
        arrays.append(np.asarray(t.weight))
        arrays.extend(np.asarray(v) for ac in t.affine for v in ac)
    if pairs is not None:
        arrays.append(pairs[2])
    if not all(np.isfinite(a).all() for a in arrays):
        raise NotVectorizable("a coefficient is not finite")
    return CanonicalObjective(nv, npas, const, linear, loads, pairs, None, notes)


def _add_linear(space: Space, atom: Atom, linear: np.ndarray, flat: np.ndarray, npas: int) -> None:
    if atom.coef is None or (type(atom.coef) is not Arr and atom.coef == 0):
        return
    dims = atom_dims(atom)
    t, p = atom.t, atom.p
    if (
        type(t) is Arr
        and type(p) is Arr
        and len(t.dims) == 1
        and len(p.dims) == 1
        and is_identity(t, t.dims[0], space.taxi_range)
        and is_identity(p, p.dims[0], space.passenger_range)
        and t.dims[0] != p.dims[0]
        and set(dims_of(atom.coef)) <= {t.dims[0], p.dims[0]}
    ):
        linear += expand(atom.coef, (t.dims[0], p.dims[0]))
        return
    space.check(dims)
    idx = (full(space, t, dims) * npas + full(space, p, dims)).reshape(-1)
    w = full(space, atom.coef, dims).reshape(-1).astype(np.float64)
    flat += np.bincount(idx, weights=w, minlength=flat.size)


def _pair_as_load(space: Space, pa: PairAtom, atoms: list[Atom], square_w: np.ndarray) -> Any:
    """sum_{a,b} M[a,b] y[t,a] y[t,b] over two full passenger dimensions of one taxi.

    When the symmetrised off-diagonal of M is one constant 2s per taxi it is s load^2 + linear
    (returns True); otherwise the diagonal is linear and the pairs a < b are returned directly as
    (i, j, q, unique) with no duplicates to merge; False when the atom has another shape."""
    if not same(pa.t1, pa.t2) or type(pa.p1) is not Arr or type(pa.p2) is not Arr:
        return False
    if len(pa.p1.dims) != 1 or len(pa.p2.dims) != 1:
        return False
    a, b = pa.p1.dims[0], pa.p2.dims[0]
    tdims = dims_of(pa.t1)
    if a == b or a in tdims or b in tdims:
        return False
    if not (
        is_identity(pa.p1, a, space.passenger_range)
        and is_identity(pa.p2, b, space.passenger_range)
    ):
        return False
    rest = tuple(d for d in dims_of(pa.coef) if d not in (a, b))
    if set(rest) - set(tdims):
        return False
    dims = (*rest, a, b)
    space.check(dims)
    m = full(space, pa.coef, dims).astype(np.float64)
    n = space.n_passengers
    s = m + np.swapaxes(m, -1, -2)
    diag = np.diagonal(m, axis1=-2, axis2=-1)
    sigma = s[..., 0, 1] if n >= 2 else np.zeros(m.shape[:-2])
    off = ~np.eye(n, dtype=bool)
    if n < 2 or np.all(s[..., off] == sigma[..., None]):
        lin_coef = make(diag - (sigma / 2)[..., None], (*rest, a))
        atoms.append(Atom(lin_coef, pa.t1, pa.p1, union(tdims, (a,))))
        t_full = full(space, pa.t1, tdims).reshape(-1)
        w_full = full(space, make(sigma / 2, rest), tdims).reshape(-1)
        square_w += np.bincount(t_full, weights=w_full, minlength=len(square_w))
        return True
    k = n * (n - 1) // 2
    if space.size(tdims) * k > MAX_PAIRS:
        raise CanonicalTooLarge(too_many_pairs(space.size(tdims) * k))
    atoms.append(Atom(make(diag, (*rest, a)), pa.t1, pa.p1, union(tdims, (a,))))
    ia, ib = np.triu_indices(n, 1)
    upper = np.broadcast_to(expand(Arr(s, dims), (*tdims, a, b)), (*space.shape(tdims), n, n))
    q = upper[..., ia, ib]
    t = full(space, pa.t1, tdims)[..., None] * n
    i, j = np.broadcast_to(t + ia, q.shape), np.broadcast_to(t + ib, q.shape)
    keep = q != 0
    unique = (not tdims) or (len(tdims) == 1 and is_identity(pa.t1, tdims[0], space.taxi_range))
    return i[keep], j[keep], q[keep], unique


def _pair_flat(
    space: Space, pa: PairAtom, flat: np.ndarray, npas: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    dims = atom_dims(pa)
    if space.size(dims) > MAX_PAIRS:
        raise CanonicalTooLarge(too_many_pairs(space.size(dims)))
    space.check(dims)
    i = (full(space, pa.t1, dims) * npas + full(space, pa.p1, dims)).reshape(-1)
    j = (full(space, pa.t2, dims) * npas + full(space, pa.p2, dims)).reshape(-1)
    q = full(space, pa.coef, dims).reshape(-1).astype(np.float64)
    eq = i == j
    if eq.any():
        flat += np.bincount(i[eq], weights=q[eq], minlength=flat.size)
    keep = ~eq & (q != 0)
    return i[keep], j[keep], q[keep]


def _merge_pairs(
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]], n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """`canonical.merge_pairs` on flat int64 keys (much faster than unique over rows)."""
    i = np.concatenate([p[0] for p in parts])
    j = np.concatenate([p[1] for p in parts])
    q = np.concatenate([p[2] for p in parts])
    if not len(q):
        return None
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    key = lo.astype(np.int64) * n + hi
    uniq, inv = np.unique(key, return_inverse=True)
    total = np.bincount(inv, weights=q, minlength=len(uniq))
    keep = total != 0
    if not keep.any():
        return None
    return uniq[keep] // n, uniq[keep] % n, total[keep]


def _load_terms(space: Space, la: LoadAtom) -> list[LoadTerm]:
    """LoadTerms for a max/min/abs load atom: one per occurrence rank of a taxi."""
    nv = space.n_taxis
    dims = atom_dims(la)
    space.check(dims)
    w = full(space, la.weight, dims).reshape(-1).astype(np.float64)
    t = full(space, la.t, dims).reshape(-1)
    args = [
        (full(space, a, dims).reshape(-1), full(space, c, dims).reshape(-1)) for a, c in la.args
    ]
    keep = w != 0
    if not keep.all():
        w, t = w[keep], t[keep]
        args = [(a[keep], c[keep]) for a, c in args]
    order = np.argsort(t, kind="stable")
    ts = t[order]
    starts = np.searchsorted(ts, ts, side="left")
    rank = np.arange(len(ts)) - starts
    out: list[LoadTerm] = []
    for r in range(int(rank.max()) + 1 if len(rank) else 0):
        sel = order[rank == r]
        tt = t[sel]
        weight = np.zeros(nv)
        weight[tt] = w[sel]
        affine = []
        for a, c in args:
            aa, cc = np.zeros(nv), np.zeros(nv)
            aa[tt] = a[sel]
            cc[tt] = c[sel]
            affine.append((aa, cc))
        out.append(LoadTerm(la.op, weight, tuple(affine), la.constant))
    return out
