"""Exact lowering of expressions to a pure MILP (linear objective, linear rows); used by compile.

Every nonlinear occurrence is lowered with a *sign* s: +1 when the minimised objective (or the
constraint) can only get worse as the occurrence grows, -1 when it can only get worse as it
shrinks, 0 when both matter.  With s = +1 an auxiliary variable only needs to be bounded below by
the true value (epigraph), with s = -1 only above (hypograph); s = 0 needs the exact, two-sided
form.  Signs propagate through linear combinations (times the coefficient's sign), through max/min
(monotone) and through binary * term products (monotone in the term), so each auxiliary stays
tight at every optimum and the MILP optimum equals the original one.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from modevolve.solvers._rows import CsrRows, Grow, RowStore, csr_from_coo
from modevolve.solvers.expr import (
    AbsExpr,
    Expr,
    LinExpr,
    MaxExpr,
    MinExpr,
    NodeExpr,
    NonlinearExpressionError,
    ProductExpr,
    SquareExpr,
    SumExpr,
    Var,
    as_number,
    parts_of,
    sign_of,
)

INF = math.inf
Form = tuple[dict[int, float], float]  # sum_j d[j] * col_j + const; treat dicts as read-only
PolyKey = tuple[tuple[int, ...], Any]  # (sorted binary var indices, atom or None)
Poly = dict[PolyKey, float]


@dataclass(frozen=True)
class SquarePrep:
    """Groups of binary linear sums L_g = k0_g + gcd_g * sum_i r_i x_i prepared for squaring."""

    grp: np.ndarray  # group of each entry
    idx: np.ndarray  # var index of each entry
    r: np.ndarray  # integer ratio coef / gcd (as float), valid where ok
    coef: np.ndarray
    g: np.ndarray  # per group step
    lens: np.ndarray
    K: np.ndarray  # number of integer levels above the minimum
    smin: np.ndarray
    ok: np.ndarray  # ratios integral and K small enough for increments / one-hot

    @staticmethod
    def build(grp: np.ndarray, idx: np.ndarray, coef: np.ndarray, n_groups: int) -> SquarePrep:
        if len(idx) > 1:  # merge repeated variables within a group
            span = int(idx.max()) + 1
            key = grp.astype(np.int64) * span + idx
            if len(np.unique(key)) != len(key):
                uk, inv = np.unique(key, return_inverse=True)
                coef = np.bincount(inv, weights=coef, minlength=len(uk))
                grp, idx = uk // span, uk % span
        keep = coef != 0.0
        grp, idx, coef = grp[keep], idx[keep], coef[keep]
        lens = np.bincount(grp, minlength=n_groups)
        g = np.full(n_groups, np.inf)
        np.minimum.at(g, grp, np.abs(coef))
        r = coef / g[grp] if len(coef) else coef
        ri = np.rint(r)
        bad = np.abs(r - ri) > 1e-9 * np.maximum(1.0, np.abs(r))
        K = np.bincount(grp, weights=np.abs(ri), minlength=n_groups)
        smin = np.bincount(grp, weights=np.minimum(ri, 0.0), minlength=n_groups)
        ok = (np.bincount(grp, weights=bad, minlength=n_groups) == 0) & (lens >= 2)
        ok &= 4 * lens + 64 >= K
        return SquarePrep(grp, idx, ri, coef, g, lens, K.astype(np.int64), smin, ok)

    def onehot_ok(self) -> np.ndarray:
        """One-hot levels are used only when they need fewer columns than pairwise products."""
        ok: np.ndarray = self.ok & (self.lens * (self.lens - 1) // 2 > self.K + 1)
        return ok


class Lowering:
    """Accumulates auxiliary columns, rows and linear costs while lowering expressions."""

    def __init__(self, lb: np.ndarray, ub: np.ndarray, binary: np.ndarray, max_terms: int):
        self.n0 = len(lb)
        self.lb0, self.ub0, self.bin0 = lb, ub, binary
        self.aux_lb, self.aux_ub, self.aux_int = Grow(np.float64), Grow(np.float64), Grow(np.bool_)
        self.rows = RowStore()
        self.cost: dict[int, float] = {}
        self.cost_blocks: list[tuple[np.ndarray, np.ndarray]] = []
        self.offset = 0.0
        self.max_terms = max_terms
        self.memo: dict[Any, Any] = {}
        self.expansions: dict[int, Poly] = {}
        self.atoms: dict[int, NodeExpr] = {}
        self.pairs: list[tuple[int, int, float]] = []
        self.pair_blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.stats: Counter[str] = Counter()

    # ------------------------------------------------------------------ columns and rows

    def new_col(self, lb: float, ub: float, integer: bool) -> int:
        self.aux_lb.append(lb)
        self.aux_ub.append(ub)
        self.aux_int.append(integer)
        self.stats["aux_binary" if integer else "aux_continuous"] += 1
        return self.n0 + self.aux_lb.n - 1

    def new_cols(self, n: int, lb: float, ub: float, integer: bool) -> int:
        start = self.n0 + self.aux_lb.n
        self.aux_lb.extend(lb, n)
        self.aux_ub.extend(ub, n)
        self.aux_int.extend(integer, n)
        self.stats["aux_binary" if integer else "aux_continuous"] += n
        return start

    def col_bounds(self, j: int) -> tuple[float, float]:
        if j < self.n0:
            return float(self.lb0[j]), float(self.ub0[j])
        k = j - self.n0
        return self.aux_lb.item(k), self.aux_ub.item(k)

    def is_binary(self, j: int) -> bool:
        return bool(self.bin0[j])

    def form_bounds(self, form: Form) -> tuple[float, float]:
        d, lo = form
        hi = lo
        for j, c in d.items():
            if c == 0.0:
                continue
            a, b = self.col_bounds(j)
            if c > 0:
                lo += c * a
                hi += c * b
            else:
                lo += c * b
                hi += c * a
        return lo, hi

    def add_cost(self, form: Form, k: float) -> None:
        d, c = form
        cost = self.cost
        for j, v in d.items():
            cost[j] = cost.get(j, 0.0) + k * v
        self.offset += k * c

    # ------------------------------------------------------------------ objective entry points

    def add_objective(self, expr: Any, sign: float) -> None:
        """Add sign * expr to the (minimised) objective."""
        lin, const, nodes = parts_of(expr)
        self.offset += sign * const
        self.add_cost((lin, 0.0), sign)
        sq_rows: list[tuple[np.ndarray, np.ndarray, float, float]] = []
        for c0, node in nodes:
            c = c0 * sign
            if c == 0.0:
                continue
            if type(node) is SquareExpr and isinstance(node.base, LinExpr):
                idx, cf = node.base._arrays()
                sq_rows.append((idx, cf, node.base._const, c))
            elif type(node) is ProductExpr or type(node) is SquareExpr:
                self._objective_product(node, c)
            else:
                self.add_cost(self.lower_node(node, sign_of(c)), c)
        if sq_rows:
            lens = np.fromiter((len(s[0]) for s in sq_rows), dtype=np.int64, count=len(sq_rows))
            self.add_squares(
                np.repeat(np.arange(len(sq_rows)), lens),
                np.concatenate([s[0] for s in sq_rows]),
                np.concatenate([s[1] for s in sq_rows]),
                np.array([s[2] for s in sq_rows]),
                np.array([s[3] for s in sq_rows]),
            )

    def add_squares(
        self, grp: np.ndarray, idx: np.ndarray, coef: np.ndarray, k0: np.ndarray, w: np.ndarray
    ) -> None:
        """Objective += sum_g w_g * (k0_g + sum_{i in g} coef_i x_i)^2 over binary x."""
        G = len(k0)
        prep = SquarePrep.build(grp, idx, coef, G)
        convex = prep.ok & (w > 0)
        onehot = prep.onehot_ok() & (w < 0)
        if convex.any() or onehot.any():
            cols, vals, gcol, const = self.square_levels(prep, k0, convex, onehot)
            self.cost_blocks.append((cols, vals * w[gcol]))
            self.offset += float(np.dot(const[convex | onehot], w[convex | onehot]))
        rest = np.flatnonzero(~(convex | onehot) & (w != 0))
        if len(rest):
            starts = np.searchsorted(prep.grp, rest, side="left")
            ends = np.searchsorted(prep.grp, rest, side="right")
            for g, s, e in zip(rest, starts, ends, strict=True):
                a_i, a_c = prep.idx[s:e], prep.coef[s:e]
                self.pair_product(a_i, a_c, float(k0[g]), a_i, a_c, float(k0[g]), float(w[g]))

    def add_constraint(self, expr: Any, lo: float, hi: float) -> None:
        """lo <= expr <= hi for an expression with nonlinear terms."""
        s = 0 if (lo > -INF and hi < INF) else (1 if hi < INF else -1)
        d, c = self.lower_expr(expr, s)
        self.rows.add(d, lo - c, hi - c)

    # ------------------------------------------------------------------ products

    def _objective_product(self, node: NodeExpr, c: float) -> None:
        if type(node) is ProductExpr:
            a, b = node.factors
            if type(a) is Var and type(b) is Var and a._nb == 0 and b._nb == 0:  # y[v,p]*y[v,q]
                i, j = a.index, b.index
                self.pairs.append((i, j, c) if i < j else (j, i, c))
                return
        else:
            assert isinstance(node, SquareExpr)
            a = b = node.base
        if a._is_linear and b._is_linear and a._nb == 0 and b._nb == 0:
            ai, ac, ak = _lin_arrays(a)
            bi, bc, bk = _lin_arrays(b)
            self.pair_product(ai, ac, ak, bi, bc, bk, c)
            return
        self._poly_objective(self.expand(node), c)

    def pair_product(
        self,
        ai: np.ndarray,
        ac: np.ndarray,
        ak: float,
        bi: np.ndarray,
        bc: np.ndarray,
        bk: float,
        c: float,
    ) -> None:
        """Objective += c * (ak + ac.x[ai]) * (bk + bc.x[bi]) for binary x."""
        n = len(ai) * len(bi)
        if n > self.max_terms:
            raise _too_large(n, self.max_terms)
        self.offset += c * ak * bk
        if ak:
            self.cost_blocks.append((np.asarray(bi), c * ak * np.asarray(bc)))
        if bk:
            self.cost_blocks.append((np.asarray(ai), c * bk * np.asarray(ac)))
        if n == 0:
            return
        ii = np.repeat(ai, len(bi))
        jj = np.tile(bi, len(ai))
        cc = c * np.outer(ac, bc).ravel()
        diag = ii == jj
        if diag.any():
            self.cost_blocks.append((ii[diag], cc[diag]))
            off = ~diag
            ii, jj, cc = ii[off], jj[off], cc[off]
        self.pair_blocks.append((np.minimum(ii, jj), np.maximum(ii, jj), cc))

    def _poly_objective(self, poly: Poly, c: float) -> None:
        for (B, atom), cp in poly.items():
            k = c * cp
            if k == 0.0:
                continue
            if atom is None:
                if not B:
                    self.offset += k
                elif len(B) == 1:
                    self.cost[B[0]] = self.cost.get(B[0], 0.0) + k
                elif len(B) == 2:
                    self.pairs.append((B[0], B[1], k))
                else:
                    w = self.and_var(B, sign_of(k))
                    self.cost[w] = self.cost.get(w, 0.0) + k
            else:
                self.add_cost(self.mccormick(B, atom, sign_of(k)), k)

    def poly_form(self, poly: Poly, s: int) -> Form:
        d: dict[int, float] = {}
        const = 0.0
        for (B, atom), cp in poly.items():
            if cp == 0.0:
                continue
            es = s * sign_of(cp)
            if atom is None:
                if not B:
                    const += cp
                    continue
                j = B[0] if len(B) == 1 else self.and_var(B, es)
                d[j] = d.get(j, 0.0) + cp
            else:
                f, fc = self.mccormick(B, atom, es)
                for j, v in f.items():
                    d[j] = d.get(j, 0.0) + cp * v
                const += cp * fc
        return d, const

    def expand(self, e: Any) -> Poly:
        """Polynomial of e: monomials of binaries, each times at most one non-binary atom."""
        c = as_number(e)
        if c is not None:
            return {((), None): c}
        if type(e) is Var:
            return {self._var_key(e.index): 1.0}
        if isinstance(e, SumExpr):
            lin, const, nodes = parts_of(e)
            p: Poly = {((), None): const} if const else {}
            for i, ci in lin.items():
                if ci:
                    k = self._var_key(i)
                    p[k] = p.get(k, 0.0) + ci
            for cn, nd in nodes:
                if cn:
                    for k, v in self.expand(nd).items():
                        p[k] = p.get(k, 0.0) + cn * v
            return p
        key = id(e)
        if key in self.expansions:
            return self.expansions[key]
        t = type(e)
        if t is ProductExpr:
            p = self._poly_mul(self.expand(e.factors[0]), self.expand(e.factors[1]))
        elif t is SquareExpr:
            q = self.expand(e.base)
            p = self._poly_mul(q, q)
        else:
            self.atoms[key] = e
            p = {((), ("n", key)): 1.0}
        self.expansions[key] = p
        return p

    def _var_key(self, i: int) -> PolyKey:
        return ((i,), None) if self.is_binary(i) else ((), ("v", i))

    def _poly_mul(self, P: Poly, Q: Poly) -> Poly:
        n = len(P) * len(Q)
        if n > self.max_terms:
            raise _too_large(n, self.max_terms)
        r: Poly = {}
        for (bp, ap), cp in P.items():
            for (bq, aq), cq in Q.items():
                if ap is not None and aq is not None:
                    raise NonlinearExpressionError(
                        "A product of two continuous / max_ / min_ / abs_ terms has no exact "
                        "MILP form; multiply such terms only by numbers or binary variables."
                    )
                b = bp if not bq else (bq if not bp else tuple(sorted(set(bp).union(bq))))
                k = (b, ap if ap is not None else aq)
                r[k] = r.get(k, 0.0) + cp * cq
        return r

    def and_var(self, B: tuple[int, ...], s: int) -> int:
        """Column equal (s=0), >= (s=+1) or <= (s=-1) the product of binaries B."""
        exact: int | None = self.memo.get(("and", B, 0))
        if exact is not None:
            return exact
        key = ("and", B, s)
        w: int | None = self.memo.get(key)
        if w is not None:
            return w
        w = self.new_col(0.0, 1.0, False)
        if s >= 0:
            row = {w: 1.0}
            for i in B:
                row[i] = -1.0
            self.rows.add(row, -(len(B) - 1.0), INF)
        if s <= 0:
            for i in B:
                self.rows.add({w: 1.0, i: -1.0}, -INF, 0.0)
        self.stats["binary_products"] += 1
        self.memo[key] = w
        return w

    def mccormick(self, B: tuple[int, ...], atom: Any, s: int) -> Form:
        """Form for prod(B) * atom: exact McCormick with the atom's bounds (B binary)."""
        if not B:
            return self._atom_form(atom, s)
        key = ("mc", B, atom, s)
        hit: Form | None = self.memo.get(key)
        if hit is not None:
            return hit
        b = B[0] if len(B) == 1 else self.and_var(B, 0)
        ed, ek = self._atom_form(atom, s)
        L, U = self.form_bounds((ed, ek))
        if not (math.isfinite(L) and math.isfinite(U)):
            raise NonlinearExpressionError(
                "A binary variable times a term needs the term to have finite bounds (here "
                f"[{L}, {U}]); give continuous variables finite bounds."
            )
        w = self.new_col(min(0.0, L), max(0.0, U), False)
        if s >= 0:  # w >= b * e
            self.rows.add(_merge({w: 1.0}, ed, -1.0, {b: -U}), ek - U, INF)
            self.rows.add(_merge({w: 1.0}, {b: -L}), 0.0, INF)
        if s <= 0:  # w <= b * e
            self.rows.add(_merge({w: 1.0}, ed, -1.0, {b: -L}), -INF, ek - L)
            self.rows.add(_merge({w: 1.0}, {b: -U}), -INF, 0.0)
        self.stats["mixed_products"] += 1
        form: Form = ({w: 1.0}, 0.0)
        self.memo[key] = form
        return form

    def _atom_form(self, atom: Any, s: int) -> Form:
        kind, ref = atom
        if kind == "v":
            return {ref: 1.0}, 0.0
        return self.lower_node(self.atoms[ref], s)

    # ------------------------------------------------------------------ general lowering

    def lower_expr(self, e: Any, s: int) -> Form:
        lin, const, nodes = parts_of(e)
        if not nodes:
            return lin, const
        d = dict(lin)
        for c, nd in nodes:
            if c == 0.0:
                continue
            f, fc = self.lower_node(nd, s * sign_of(c))
            for j, v in f.items():
                d[j] = d.get(j, 0.0) + c * v
            const += c * fc
        return d, const

    def lower_node(self, node: NodeExpr, s: int) -> Form:
        key = (id(node), s)
        hit: Form | None = self.memo.get(key)
        if hit is not None:
            return hit
        if type(node) is MaxExpr:
            form = self._lower_max([(a, 1.0) for a in node.args], node.constant, s, False)
        elif type(node) is MinExpr:
            const = None if node.constant is None else -node.constant
            d, c = self._lower_max([(a, -1.0) for a in node.args], const, -s, False)
            form = ({j: -v for j, v in d.items()}, -c)
        elif type(node) is AbsExpr:
            form = self._lower_max([(node.arg, 1.0), (node.arg, -1.0)], None, s, True)
        elif type(node) is SquareExpr and isinstance(node.base, LinExpr):
            form = self._square_form(node, s)
        else:
            form = self.poly_form(self.expand(node), s)
        self.memo[key] = form
        return form

    def _square_form(self, node: SquareExpr, s: int) -> Form:
        base = node.base
        assert isinstance(base, LinExpr)
        idx, cf = base._arrays()
        k0 = np.array([base._const])
        prep = SquarePrep.build(np.zeros(len(idx), np.int64), idx, cf, 1)
        convex = prep.ok & (s > 0)
        onehot = prep.onehot_ok() & (s <= 0)
        if not (convex[0] or onehot[0]):
            return self.poly_form(self.expand(node), s)
        cols, vals, _, const = self.square_levels(prep, k0, convex, onehot)
        return dict(zip(cols.tolist(), vals.tolist(), strict=True)), float(const[0])

    def square_levels(
        self, prep: SquarePrep, k0: np.ndarray, convex: np.ndarray, onehot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Columns representing (k0_g + L_g)^2 for the selected groups.

        convex groups: continuous increments z_k in [0, 1] with sum_k z_k = S - S_min and cost
        v(S_min + k) - v(S_min + k - 1) (an epigraph: tight since v is convex).
        onehot groups: binaries u_k, sum_k u_k = 1, sum_k k u_k = S - S_min, cost v(S_min + k)
        (exact in both directions).  Returns (cols, values, group of col, constant per group).
        """
        g, smin, K = prep.g, prep.smin, prep.K
        const = np.zeros(len(k0))
        out_cols, out_vals, out_grp = [], [], []
        for mode, sel in (("convex", convex), ("onehot", onehot)):
            gs = np.flatnonzero(sel)
            if not len(gs):
                continue
            n_lv = K[gs] + (1 if mode == "onehot" else 0)
            total = int(n_lv.sum())
            start = self.new_cols(total, 0.0, 1.0, mode == "onehot")
            cols = start + np.arange(total)
            gcol = np.repeat(gs, n_lv)
            first = np.repeat(np.cumsum(n_lv) - n_lv, n_lv)
            k = np.arange(total) - first + (1 if mode == "convex" else 0)
            level = smin[gcol] + k
            val = (k0[gcol] + g[gcol] * level) ** 2
            if mode == "convex":
                val = val - (k0[gcol] + g[gcol] * (level - 1)) ** 2
                const[gs] = (k0[gs] + g[gs] * smin[gs]) ** 2
            # link row per group: sum r_i x_i - sum (k or 1) * col = smin
            ent = np.isin(prep.grp, gs)
            lrow_local = np.searchsorted(gs, prep.grp[ent])
            link_coef = -np.ones(total) if mode == "convex" else -k.astype(np.float64)
            lrows = np.concatenate([lrow_local, np.searchsorted(gs, gcol)])
            lcols = np.concatenate([prep.idx[ent], cols])
            lvals = np.concatenate([prep.r[ent], link_coef])
            nz = lvals != 0.0
            ip, ix, dv = csr_from_coo(lrows[nz], lcols[nz], lvals[nz], len(gs))
            self.rows.add_block(CsrRows(ip, ix, dv, smin[gs].copy(), smin[gs].copy()))
            if mode == "onehot":
                ip = np.zeros(len(gs) + 1, np.int64)
                np.cumsum(n_lv, out=ip[1:])
                ones = np.ones(len(gs))
                self.rows.add_block(CsrRows(ip, cols, np.ones(total), ones, ones.copy()))
            self.stats[f"squares_{mode}"] += len(gs)
            out_cols.append(cols)
            out_vals.append(val)
            out_grp.append(gcol)
        cat = np.concatenate
        return cat(out_cols), cat(out_vals), cat(out_grp), const

    def _lower_max(
        self, args: list[tuple[Any, float]], const: float | None, s: int, nonneg: bool
    ) -> Form:
        """Form for max_i(m_i * e_i [, const]); abs uses nonneg=True (value >= 0)."""
        forms: list[Form] = []
        for e, m in args:
            d, k = self.lower_expr(e, s * int(m))
            if m != 1.0:
                d, k = {j: m * v for j, v in d.items()}, m * k
            forms.append((d, k))
        if const is not None:
            forms.append(({}, const))
        bnds = [self.form_bounds(f) for f in forms]
        alive = [True] * len(forms)
        for j in range(len(forms)):  # drop arguments that can never be the strict maximum
            for k in range(len(forms)):
                if k != j and alive[k] and bnds[k][0] >= bnds[j][1]:
                    alive[j] = False
                    break
        forms = [f for f, a in zip(forms, alive, strict=True) if a]
        bnds = [b for b, a in zip(bnds, alive, strict=True) if a]
        if len(forms) == 1:
            return forms[0]
        lo = max(b[0] for b in bnds)
        hi = max(b[1] for b in bnds)
        if nonneg:
            lo = max(lo, 0.0)
        t = self.new_col(lo, hi, False)
        self.stats["max_min_abs"] += 1
        if s >= 0:  # t >= every argument
            for d, k in forms:
                self.rows.add(_merge({t: 1.0}, d, -1.0), k, INF)
        if s <= 0:  # t <= the argument picked by the binaries
            if not (math.isfinite(hi) and all(math.isfinite(b[0]) for b in bnds)):
                raise NonlinearExpressionError(
                    "This max_/min_/abs_ term appears where its exact MILP form needs finite "
                    "bounds on its arguments; give continuous variables finite bounds."
                )
            if len(forms) == 2:
                dl = self.new_col(0.0, 1.0, True)
                (d0, k0), (d1, k1) = forms
                m0, m1 = hi - bnds[0][0], hi - bnds[1][0]
                self.rows.add(_merge({t: 1.0, dl: m0}, d0, -1.0), -INF, k0 + m0)
                self.rows.add(_merge({t: 1.0, dl: -m1}, d1, -1.0), -INF, k1)
            else:
                pick = [self.new_col(0.0, 1.0, True) for _ in forms]
                self.rows.add(dict.fromkeys(pick, 1.0), 1.0, 1.0)
                for (d, k), (lo_i, _), dl in zip(forms, bnds, pick, strict=True):
                    m = hi - lo_i
                    self.rows.add(_merge({t: 1.0, dl: m}, d, -1.0), -INF, k + m)
        return {t: 1.0}, 0.0

    # ------------------------------------------------------------------ output

    def finish(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, CsrRows]:
        """(col_lower, col_upper, integer, cost) over all columns, and the lowering's rows."""
        self._flush_pairs()
        n = self.n0 + self.aux_lb.n
        cost = np.zeros(n)
        if self.cost:
            keys = np.fromiter(self.cost.keys(), dtype=np.int64, count=len(self.cost))
            vals = np.fromiter(self.cost.values(), dtype=np.float64, count=len(self.cost))
            np.add.at(cost, keys, vals)
        for idx, vals in self.cost_blocks:
            np.add.at(cost, idx, vals)
        lower = np.concatenate([self.lb0, self.aux_lb.view()])
        upper = np.concatenate([self.ub0, self.aux_ub.view()])
        integer = np.concatenate([self.bin0, self.aux_int.view()])
        return lower, upper, integer, cost, self.rows.csr()

    def _flush_pairs(self) -> None:
        """Lower all objective products of two binaries at once, one column per distinct pair."""
        blocks = list(self.pair_blocks)
        if self.pairs:
            arr = np.array(self.pairs, dtype=np.float64)
            blocks.append((arr[:, 0].astype(np.int64), arr[:, 1].astype(np.int64), arr[:, 2]))
        if not blocks:
            return
        ii = np.concatenate([b[0] for b in blocks]).astype(np.int64)
        jj = np.concatenate([b[1] for b in blocks]).astype(np.int64)
        cc = np.concatenate([b[2] for b in blocks])
        keys, inv = np.unique(ii * self.n0 + jj, return_inverse=True)
        coef = np.bincount(inv, weights=cc, minlength=len(keys))
        nz = coef != 0.0
        keys, coef = keys[nz], coef[nz]
        if len(keys) > self.max_terms:
            raise _too_large(len(keys), self.max_terms)
        ii, jj = keys // self.n0, keys % self.n0
        n = len(keys)
        if n == 0:
            return
        w = self.new_cols(n, 0.0, 1.0, False) + np.arange(n)
        self.stats["binary_products"] += n
        self.cost_blocks.append((w, coef))
        pos = coef > 0
        npos = int(pos.sum())
        if npos:  # w >= x_i + x_j - 1
            cols = np.column_stack([w[pos], ii[pos], jj[pos]]).ravel()
            data = np.tile([1.0, -1.0, -1.0], npos)
            lo = np.full(npos, -1.0)
            ip = np.arange(0, 3 * npos + 1, 3, dtype=np.int64)
            self.rows.add_block(CsrRows(ip, cols, data, lo, np.full(npos, INF)))
        neg = ~pos
        nneg = n - npos
        if nneg:  # w <= x_i, w <= x_j
            wn = np.repeat(w[neg], 2)
            other = np.column_stack([ii[neg], jj[neg]]).ravel()
            cols = np.column_stack([wn, other]).ravel()
            data = np.tile([1.0, -1.0], 2 * nneg)
            ip = np.arange(0, 4 * nneg + 1, 2, dtype=np.int64)
            z = np.zeros(2 * nneg)
            self.rows.add_block(CsrRows(ip, cols, data, np.full(2 * nneg, -INF), z))


def _lin_arrays(e: Expr) -> tuple[np.ndarray, np.ndarray, float]:
    if type(e) is Var:
        return np.array([e.index], np.int64), np.ones(1), 0.0
    assert isinstance(e, SumExpr)
    idx, cf = e._arrays()
    return idx, cf, e._const


def _merge(
    base: dict[int, float],
    d: dict[int, float] | None = None,
    k: float = 1.0,
    extra: dict[int, float] | None = None,
) -> dict[int, float]:
    """base + k * d + extra as a new dict (duplicate columns merged)."""
    out = dict(base)
    if d:
        for j, v in d.items():
            out[j] = out.get(j, 0.0) + k * v
    if extra:
        for j, v in extra.items():
            out[j] = out.get(j, 0.0) + v
    return out


def _too_large(n: int, cap: int) -> NonlinearExpressionError:
    return NonlinearExpressionError(
        f"Objective too large: expanding products/squares needs {n} pairwise terms "
        f"(limit {cap}). Square only per-taxi sums (e.g. (gb.quicksum(y[v, p] for p in P)) ** 2 "
        "with a positive weight), or use linear or max_ terms instead of products of long sums."
    )
