"""Array values of the vectorising compiler: parameters over loop dimensions and y-forms.

A loop variable over taxis or passengers becomes a *dimension* (an integer id with a size). A
parameter is an `Arr`: a numpy array whose axes are some dimensions (`dims`, in any order). A
form in the decision variables is a `Lin` (constant + `Atom`s) or a `Quad` (a `Lin` plus
`LoadAtom`s and `PairAtom`s). Every atom holds arrays over its own dimensions; the `bound` ones
are summed over (a reduction only moves dimensions into `bound`, nothing is materialised until
`vectorize_canonical.to_canonical`). Flat y indices are taxi-major (see `canonical.py`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

#: Caps: elements of one materialised array and its dimensions (pairwise products: MAX_PAIRS of
#: the canonical form, beyond which the objective is refused, not interpreted term by term).
MAX_ELEMENTS = 20_000_000
MAX_DIMS = 3


Num = float | int
Val = Any  # Arr | Python number


class NotVectorizable(Exception):
    """The program uses something the vectoriser does not cover; `reason` says what."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True, slots=True, eq=False)
class Arr:
    """A parameter array: axis i of `a` is dimension `dims[i]` (full size)."""

    a: np.ndarray
    dims: tuple[int, ...]


class Space:
    """The dimensions of one compilation, and identity arrays of the tables."""

    def __init__(self, n_taxis: int, n_passengers: int) -> None:
        self.sizes: list[int] = []
        self.n_taxis = n_taxis
        self.n_passengers = n_passengers
        self.taxi_range = np.arange(n_taxis)
        self.passenger_range = np.arange(n_passengers)

    def new(self, size: int) -> int:
        self.sizes.append(int(size))
        return len(self.sizes) - 1

    def size(self, dims: Iterable[int]) -> int:
        n = 1
        for d in dims:
            n *= self.sizes[d]
        return n

    def check(self, dims: tuple[int, ...]) -> None:
        if len(dims) > MAX_DIMS:
            raise NotVectorizable(f"an array over {len(dims)} loop dimensions")
        if self.size(dims) > MAX_ELEMENTS:
            raise NotVectorizable(f"an array of {self.size(dims)} elements")

    def shape(self, dims: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(self.sizes[d] for d in dims)


def dims_of(x: Any) -> tuple[int, ...]:
    return x.dims if type(x) is Arr else ()


def union(*dimss: tuple[int, ...]) -> tuple[int, ...]:
    out: set[int] = set()
    for ds in dimss:
        out.update(ds)
    return tuple(sorted(out))


def expand(x: Val, target: tuple[int, ...]) -> Any:
    """`x` as an array broadcastable over `target` (axes in target order; numbers unchanged)."""
    if type(x) is not Arr:
        return x
    dims = x.dims
    if dims == target:
        return x.a
    a = x.a
    pos = [target.index(d) for d in dims]
    if pos != sorted(pos):
        perm = sorted(range(len(dims)), key=lambda i: pos[i])
        a = a.transpose(perm)
        pos = [pos[i] for i in perm]
    shape = [1] * len(target)
    for p, n in zip(pos, a.shape, strict=True):
        shape[p] = n
    return a.reshape(shape)


def make(a: Any, dims: tuple[int, ...]) -> Val:
    """An Arr, or a Python float for 0-d results."""
    if not dims:
        return float(np.asarray(a).reshape(()))
    return Arr(np.asarray(a), dims)


def binop(space: Space, fn: Callable[[Any, Any], Any], x: Val, y: Val) -> Val:
    """Elementwise `fn` with broadcasting over the union of the dimensions."""
    if type(y) is not Arr and (
        (fn is np.multiply and y == 1) or (fn in (np.add, np.subtract) and y == 0)
    ):
        return x if type(x) is Arr else make(fn(float(x), float(y)), ())
    if type(x) is not Arr and ((fn is np.multiply and x == 1) or (fn is np.add and x == 0)):
        return y if type(y) is Arr else make(fn(float(x), float(y)), ())
    dims = union(dims_of(x), dims_of(y))
    space.check(dims)
    return make(fn(as_float(expand(x, dims)), as_float(expand(y, dims))), dims)


def unop(fn: Callable[[Any], Any], x: Val) -> Val:
    if type(x) is Arr:
        return Arr(fn(as_float(x.a)), x.dims)
    return make(fn(float(x)), ())


def as_float(a: Any) -> Any:
    """Arithmetic is done in float64 (no silent int64 overflow)."""
    if type(a) is np.ndarray and a.dtype.kind in "iub":
        return a.astype(np.float64)
    return a


def full(space: Space, x: Val, dims: tuple[int, ...]) -> np.ndarray:
    """`x` materialised over `dims` (a new or broadcast array of the full shape)."""
    return np.broadcast_to(expand(x, dims), space.shape(dims))


def where(space: Space, m: Val, a: Val, b: Val) -> Val:
    """np.where(m, a, b); on irregular boolean masks np.where is slow (branch misses), so finite
    operands are blended exactly by arithmetic (x * 1 == x, x * 0 == 0) or a table lookup."""
    dims = union(dims_of(m), dims_of(a), dims_of(b))
    space.check(dims)
    mm, aa, bb = expand(m, dims), expand(a, dims), expand(b, dims)
    if type(m) is Arr and mm.dtype == bool:
        if type(a) is not Arr and type(b) is not Arr and math.isfinite(a) and math.isfinite(b):
            if b == 0:
                return make(mm * float(a), dims)
            if a == 0:
                return make(~mm * float(b), dims)
            return make(np.array([b, a], np.float64)[mm.view(np.uint8)], dims)
        r = None
        if type(b) is not Arr and b == 0:
            r = as_float(aa) * mm
        elif type(a) is not Arr and a == 0:
            r = as_float(bb) * ~mm
        elif type(a) is Arr and type(b) is Arr:
            r = as_float(aa) * mm
            r = r + as_float(bb) * ~mm
        if r is not None and r.shape == space.shape(dims) and np.isfinite(r).all():
            return make(r, dims)
    return make(np.where(mm, aa, bb), dims)


def reduce_sum(space: Space, x: Val, dims: Iterable[int]) -> Val:
    """Sum over `dims` (a dimension `x` does not depend on multiplies by its size)."""
    dims = tuple(dims)
    if not dims:
        return x
    xd = dims_of(x)
    scale = space.size(d for d in dims if d not in xd)
    axes = tuple(i for i, d in enumerate(xd) if d in dims)
    if axes:
        assert type(x) is Arr
        rest = tuple(d for d in xd if d not in dims)
        x = make(x.a.sum(axis=axes), rest)
    return times(x, scale) if scale != 1 else x


def times(x: Val, s: float) -> Val:
    """x * s for an Arr or a number."""
    return Arr(as_float(x.a) * s, x.dims) if type(x) is Arr else x * s


def relabel_arr(x: Val, mapping: Mapping[int, int]) -> Val:
    if type(x) is Arr and any(d in mapping for d in x.dims):
        return Arr(x.a, tuple(mapping.get(d, d) for d in x.dims))
    return x


def gather(space: Space, source: np.ndarray, index: list[Val]) -> Val:
    """source[index[0], index[1], ...] with each index an int position array (or int)."""
    dims = union(*(dims_of(i) for i in index))
    space.check(dims)
    if (
        len(index) == 2
        and source.ndim == 2
        and all(type(i) is Arr and len(i.dims) == 1 for i in index)
        and index[0].dims != index[1].dims
    ):
        i, j = index
        out = np.take(np.take(source, i.a, axis=0), j.a, axis=1)
        return Arr(out, (i.dims[0], j.dims[0]))
    idx = tuple(expand(i, dims) if type(i) is Arr else int(i) for i in index)
    return make(source[idx], dims) if dims else source[idx].item()


def same(x: Val, y: Val) -> bool:
    """The same values over the same dimensions (cheap identity test first)."""
    if x is y:
        return True
    if type(x) is Arr and type(y) is Arr:
        return set(x.dims) == set(y.dims) and bool(
            np.array_equal(x.a, expand(y, x.dims) if x.dims != y.dims else y.a)
        )
    if type(x) is Arr or type(y) is Arr:
        return False
    return bool(x == y)


def is_identity(x: Val, dim: int, identity: np.ndarray) -> bool:
    """`x` is the positions 0..n-1 along exactly `dim`."""
    if type(x) is not Arr or x.dims != (dim,):
        return False
    return x.a is identity or (len(x.a) == len(identity) and bool(np.array_equal(x.a, identity)))


# ------------------------------------------------------------------------------------------------
# forms in the decision variables


@dataclass(frozen=True, slots=True, eq=False)
class Atom:
    """sum over `bound` of coef * y[t, p] (t, p: taxi and passenger positions)."""

    coef: Val
    t: Val
    p: Val
    bound: tuple[int, ...] = ()


@dataclass(frozen=True, slots=True, eq=False)
class LoadAtom:
    """sum over `bound` of weight * op(a_i * load[t] + c_i ..., [constant]); "square" has one
    argument (1, 0): weight * load[t] ** 2."""

    op: str
    weight: Val
    t: Val
    args: tuple[tuple[Val, Val], ...]
    constant: float | None = None
    bound: tuple[int, ...] = ()


@dataclass(frozen=True, slots=True, eq=False)
class PairAtom:
    """sum over `bound` of coef * y[t1, p1] * y[t2, p2]."""

    coef: Val
    t1: Val
    p1: Val
    t2: Val
    p2: Val
    bound: tuple[int, ...] = ()


AnyAtom = Atom | LoadAtom | PairAtom


def _weight_name(atom: AnyAtom) -> str:
    return "weight" if type(atom) is LoadAtom else "coef"


def _fields(atom: AnyAtom) -> list[Val]:
    if type(atom) is Atom:
        return [atom.t, atom.p]
    if type(atom) is PairAtom:
        return [atom.t1, atom.p1, atom.t2, atom.p2]
    assert type(atom) is LoadAtom
    return [atom.t, *(v for arg in atom.args for v in arg)]


def atom_dims(atom: AnyAtom) -> tuple[int, ...]:
    w = getattr(atom, _weight_name(atom))
    return union(dims_of(w), *(dims_of(f) for f in _fields(atom)))


def atom_free(atom: AnyAtom) -> tuple[int, ...]:
    return tuple(d for d in atom_dims(atom) if d not in atom.bound)


def bind(space: Space, atom: AnyAtom, dims: tuple[int, ...]) -> AnyAtom:
    """Sum the atom over `dims` (free dimensions): they become bound, and bound dimensions only
    the weight depends on are summed out of it at once."""
    all_dims = atom_dims(atom)
    name = _weight_name(atom)
    w = getattr(atom, name)
    scale = space.size(d for d in dims if d not in all_dims)
    bound = union(atom.bound, tuple(d for d in dims if d in all_dims))
    other = union(*(dims_of(f) for f in _fields(atom)))
    only = tuple(d for d in bound if d not in other)
    if only:
        w = reduce_sum(space, w, only)
        bound = tuple(d for d in bound if d not in only)
    if scale != 1:
        w = times(w, scale)
    return replace(atom, **{name: w, "bound": bound})


def scale_atom(space: Space, atom: AnyAtom, s: Val) -> AnyAtom:
    name = _weight_name(atom)
    if set(dims_of(s)) & set(atom.bound):
        raise NotVectorizable("a factor depends on a finished loop")
    return replace(atom, **{name: binop(space, np.multiply, getattr(atom, name), s)})


def mask_atom(space: Space, atom: AnyAtom, m: Val) -> AnyAtom:
    name = _weight_name(atom)
    return replace(atom, **{name: where(space, m, getattr(atom, name), 0.0)})


def relabel_atom(atom: AnyAtom, mapping: Mapping[int, int]) -> AnyAtom:
    if isinstance(atom, PairAtom):
        names: tuple[str, ...] = ("coef", "t1", "p1", "t2", "p2")
    elif isinstance(atom, LoadAtom):
        names = ("weight", "t")
    else:
        names = ("coef", "t", "p")
    changes: dict[str, Any] = {f: relabel_arr(getattr(atom, f), mapping) for f in names}
    if isinstance(atom, LoadAtom):
        changes["args"] = tuple(
            (relabel_arr(a, mapping), relabel_arr(c, mapping)) for a, c in atom.args
        )
    changes["bound"] = tuple(sorted(mapping.get(d, d) for d in atom.bound))
    return replace(atom, **changes)


@dataclass(frozen=True, slots=True, eq=False)
class Lin:
    """const + sum of atoms: an affine form in y over the free dimensions."""

    const: Val
    atoms: tuple[Atom, ...] = ()


@dataclass(frozen=True, slots=True, eq=False)
class Quad:
    """An affine part plus load functions and pairwise products."""

    lin: Lin
    loads: tuple[LoadAtom, ...] = ()
    pairs: tuple[PairAtom, ...] = ()


Form = Lin | Quad


def quad(f: Form) -> Quad:
    return f if type(f) is Quad else Quad(f)  # type: ignore[arg-type]


def simplify(q: Quad) -> Form:
    return q.lin if not q.loads and not q.pairs else q


def form_atoms(f: Form) -> list[AnyAtom]:
    q = quad(f)
    return [*q.lin.atoms, *q.loads, *q.pairs]


def free_dims(f: Form) -> tuple[int, ...]:
    q = quad(f)
    return union(dims_of(q.lin.const), *(atom_free(a) for a in form_atoms(q)))


def _rebuild(q: Quad, const: Val, atoms: list[AnyAtom]) -> Form:
    return simplify(
        Quad(
            Lin(const, tuple(a for a in atoms if type(a) is Atom)),
            tuple(a for a in atoms if type(a) is LoadAtom),
            tuple(a for a in atoms if type(a) is PairAtom),
        )
    )


def add_forms(space: Space, x: Val | Form, y: Val | Form, sign: float = 1.0) -> Form:
    """x + sign * y where at least one is a form."""
    qx = quad(x) if type(x) in (Lin, Quad) else Quad(Lin(x))
    if type(y) in (Lin, Quad):
        qy = quad(scale_form(space, y, -1.0) if sign < 0 else y)
    else:
        yv: Val = y
        qy = Quad(Lin(-yv if sign < 0 else yv))
    const = binop(space, np.add, qx.lin.const, qy.lin.const)
    return _rebuild(qx, const, [*form_atoms(qx), *form_atoms(qy)])


def scale_form(space: Space, f: Form, s: Val) -> Form:
    q = quad(f)
    c = q.lin.const
    # a zero constant stays zero (a non-finite factor also reaches the atoms, and is refused)
    const = 0.0 if type(c) is not Arr and c == 0 else binop(space, np.multiply, c, s)
    return _rebuild(q, const, [scale_atom(space, a, s) for a in form_atoms(q)])


def mask_form(space: Space, f: Form, m: Val) -> Form:
    q = quad(f)
    const = where(space, m, q.lin.const, 0.0)
    return _rebuild(q, const, [mask_atom(space, a, m) for a in form_atoms(q)])


def reduce_form(space: Space, f: Form, dims: tuple[int, ...]) -> Form:
    q = quad(f)
    const = reduce_sum(space, q.lin.const, dims)
    return _rebuild(q, const, [bind(space, a, dims) for a in form_atoms(q)])


def relabel_form(f: Form, mapping: Mapping[int, int]) -> Form:
    q = quad(f)
    const = relabel_arr(q.lin.const, mapping)
    return _rebuild(q, const, [relabel_atom(a, mapping) for a in form_atoms(q)])


def fresh_bound(space: Space, f: Form) -> Form:
    """A copy whose bound dimensions are new (to multiply a form by itself)."""
    mapping: dict[int, int] = {}
    for a in form_atoms(f):
        for d in a.bound:
            if d not in mapping:
                mapping[d] = space.new(space.sizes[d])
    return relabel_form(f, mapping) if mapping else f


def load_form(space: Space, f: Form) -> tuple[Val, Val, Val] | None:
    """(t, a, c) when f = a * load[t] + c over its free dimensions, else None."""
    if type(f) is not Lin or not f.atoms:
        return None
    t: Val = None
    a: Val = 0.0
    for atom in f.atoms:
        if len(atom.bound) != 1:
            return None
        q = atom.bound[0]
        if not is_identity(atom.p, q, space.passenger_range):
            return None
        if q in dims_of(atom.t) or q in dims_of(atom.coef):
            return None
        if t is None:
            t = atom.t
        elif not same(t, atom.t):
            return None
        a = binop(space, np.add, a, atom.coef)
    return t, a, f.const


def load_lin(space: Space, t: Val, coef: Val) -> Atom:
    """coef * load[t] as an atom over a new passenger dimension."""
    q = space.new(space.n_passengers)
    return Atom(coef, t, Arr(space.passenger_range, (q,)), (q,))


def square_load(space: Space, t: Val, a: Val, c: Val, b: Val | None = None, d: Val = 0.0) -> Form:
    """(a k + c)(b k + d) at k = load[t] (b = None: the square), as w k^2 + linear + const."""
    if b is None:
        b, d = a, c
    mul = np.multiply
    w = binop(space, mul, a, b)
    lin_coef = binop(space, np.add, binop(space, mul, a, d), binop(space, mul, b, c))
    const = binop(space, mul, c, d)
    loads = (LoadAtom("square", w, t, ((1.0, 0.0),)),)
    return Quad(Lin(const, (load_lin(space, t, lin_coef),)), loads)


def mul_forms(space: Space, x: Val | Form, y: Val | Form) -> Val | Form:
    """x * y where at least one is a form (quadratic at most)."""
    fx = type(x) in (Lin, Quad)
    fy = type(y) in (Lin, Quad)
    if not fx:
        return scale_form(space, y, x)
    if not fy:
        return scale_form(space, x, y)
    if type(x) is Quad or type(y) is Quad:
        if (type(x) is Quad and (x.loads or x.pairs)) or (type(y) is Quad and (y.loads or y.pairs)):
            raise NotVectorizable("a product of a quadratic form and an expression")
        x, y = quad(x).lin, quad(y).lin
    assert type(x) is Lin and type(y) is Lin
    if not x.atoms:
        return scale_form(space, y, x.const)
    if not y.atoms:
        return scale_form(space, x, y.const)
    lx, ly = load_form(space, x), load_form(space, y)
    if lx is not None and ly is not None and same(lx[0], ly[0]):
        if same(lx[1], ly[1]) and same(lx[2], ly[2]):
            return square_load(space, lx[0], lx[1], lx[2])
        return square_load(space, lx[0], lx[1], lx[2], ly[1], ly[2])
    if set(b for a in x.atoms for b in a.bound) & set(b for a in y.atoms for b in a.bound):
        y = fresh_bound(space, y)
        assert type(y) is Lin
    out: Form = add_forms(
        space, scale_form(space, Lin(0.0, x.atoms), y.const), scale_form(space, y, x.const)
    )
    pairs = []
    for ax in x.atoms:
        for ay in y.atoms:
            coef = binop(space, np.multiply, ax.coef, ay.coef)
            pairs.append(PairAtom(coef, ax.t, ax.p, ay.t, ay.p, union(ax.bound, ay.bound)))
    q = quad(out)
    return Quad(q.lin, q.loads, (*q.pairs, *pairs))


def load_op(space: Space, op: str, args: list[Val | Form], constant: float | None) -> Form:
    """gb.max_/min_/abs_ of load forms of one taxi and parameters."""
    t: Val = None
    affine: list[tuple[Val, Val]] = []
    for x in args:
        if type(x) in (Lin, Quad):
            lf = load_form(space, simplify(quad(x)))
            if lf is None:
                raise NotVectorizable(f"gb.{op}_ of an expression that is not a taxi's load")
            if t is not None and not same(t, lf[0]):
                raise NotVectorizable(f"gb.{op}_ of the loads of different taxis")
            t = lf[0]
            affine.append((lf[1], lf[2]))
        else:
            affine.append((0.0, x))
    assert t is not None
    return Quad(Lin(0.0), (LoadAtom(op, 1.0, t, tuple(affine), constant),))
