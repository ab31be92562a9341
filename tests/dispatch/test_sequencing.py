"""Level-2 sequencing (eq:2nd): exact DP / branch and bound vs brute force and the MILP."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modevolve.dispatch.sequencing import (
    ENUMERATION_LIMIT,
    LOCAL_SEARCH_LIMIT,
    SequenceJob,
    evaluate_order,
    sequence,
    sequence_brute_force,
    sequence_exact,
    sequence_local_search,
    sequence_many,
    sequence_milp,
    sequence_same_size,
)

# 3 zones, not symmetric, no triangle inequality (0 -> 2 = 200 but 0 -> 1 -> 2 = 150)
TT3 = np.array([[0, 100, 200], [150, 0, 50], [300, 80, 0]], dtype=np.int64)


@st.composite
def instances(draw, n_min: int = 0, n_max: int = 7):
    """Random instances on small random matrices (zeros and ties are likely, waits occur)."""
    zones = draw(st.integers(1, 5))
    hi = draw(st.sampled_from([3, 40, 1500]))
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(n_min, n_max))
    rng = np.random.default_rng(seed)
    tt = rng.integers(0, hi, (zones, zones))
    np.fill_diagonal(tt, 0)
    horizon = draw(st.sampled_from([5, 300, 1200, 20000]))
    return (
        int(rng.integers(0, zones)),
        int(rng.integers(0, 600)),
        rng.integers(0, zones, n).tolist(),
        rng.integers(0, zones, n).tolist(),
        rng.integers(0, horizon, n).tolist(),
        tt,
    )


def nyc_like(rng: np.random.Generator, n: int):
    """A 19-zone instance with travel times in [245, 1500] s and requests in [0, 1200)."""
    tt = rng.integers(245, 1501, (19, 19))
    np.fill_diagonal(tt, 0)
    o, d, r = (rng.integers(0, 19, n), rng.integers(0, 19, n), rng.integers(0, 1200, n))
    return int(rng.integers(0, 19)), int(rng.integers(0, 600)), o, d, r, tt


def check_consistent(res, inst) -> None:
    """The reported order is a permutation and its times are what evaluate_order computes."""
    start, t0, o, d, r, tt = inst
    assert sorted(res.order) == list(range(len(o)))
    again = evaluate_order(start, t0, o, d, r, tt, res.order)
    assert (again.pickup_arrival, again.pickup, again.dropoff, again.total_wait) == (
        res.pickup_arrival,
        res.pickup,
        res.dropoff,
        res.total_wait,
    )


def test_evaluate_order_hand_computed() -> None:
    # p0: 1 -> 2 at 900, p1: 2 -> 0 at 1500, p2: 0 -> 1 at 1000; taxi at zone 0, free at 1000
    res = evaluate_order(0, 1000, [1, 2, 0], [2, 0, 1], [900, 1500, 1000], TT3, [0, 1, 2])
    # a1 = 1000 + 100 = 1100, wait 200, drop 1150; a2 = 1150 + 0 = 1150 < 1500: wait 0,
    # drop 1500 + 300 = 1800; a3 = 1800 + 0, wait 800, drop 1900
    assert res.pickup_arrival == (1100, 1150, 1800)
    assert res.pickup == (1100, 1500, 1800)
    assert res.dropoff == (1150, 1800, 1900)
    assert res.total_wait == 1000
    assert res.finish == 1900
    other = evaluate_order(0, 1000, [1, 2, 0], [2, 0, 1], [900, 1500, 1000], TT3, (2, 0, 1))
    # a = 1000 (wait 0), drop 1100; a = 1100 + 150 + ... : 1100 + TR[1,1] = 1100, wait 200,
    # drop 1150; a = 1150 + TR[2,2] = 1150 < 1500, wait 0, drop 1800
    assert other.pickup_arrival == (1000, 1100, 1150)
    assert other.pickup == (1000, 1100, 1500)
    assert other.total_wait == 200
    best = sequence_exact(0, 1000, [1, 2, 0], [2, 0, 1], [900, 1500, 1000], TT3)
    assert best.total_wait == 200 and best.order == (2, 0, 1)


def test_future_request_waits_for_passenger() -> None:
    res = sequence(0, 0, [1], [2], [5000], TT3)
    assert res.pickup_arrival == (100,) and res.pickup == (5000,) and res.dropoff == (5050,)
    assert res.total_wait == 0
    both = sequence(0, 0, [1, 2], [2, 1], [5000, 6000], TT3)
    assert both.total_wait == 0 and both.order == (0, 1) and both.pickup == (5000, 6000)


@pytest.mark.parametrize(
    "solver",
    [sequence, sequence_exact, sequence_local_search, sequence_brute_force, sequence_milp],
)
def test_empty_and_single(solver) -> None:
    empty = solver(1, 70, [], [], [], TT3)
    assert empty.order == () and empty.pickup == () and empty.total_wait == 0
    assert empty.finish is None
    one = solver(1, 70, [2], [0], [10], TT3)
    assert one.order == (0,) and one.pickup_arrival == (120,) and one.dropoff == (420,)
    assert one.total_wait == 110


def test_methods_and_exact_limit() -> None:
    inst = nyc_like(np.random.default_rng(3), 8)
    assert sequence(*inst).method == "exact"
    assert sequence(*inst, exact_limit=7).method == "local-search"
    assert sequence_brute_force(0, 0, [1], [2], [0], TT3).method == "brute-force"
    assert sequence_milp(0, 0, [1], [2], [0], TT3).method == "milp"


def test_ties_go_to_smallest_order() -> None:
    tt = np.zeros((2, 2), dtype=np.int64)
    for n in range(6):
        for algorithm in ("auto", "dp", "bnb"):
            res = sequence_exact(0, 0, [1] * n, [0] * n, [0] * n, tt, algorithm=algorithm)
            assert res.order == tuple(range(n)) and res.total_wait == 0


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(n_max=7))
def test_exact_equals_brute_force(inst) -> None:
    brute = sequence_brute_force(*inst)
    for algorithm in ("auto", "dp", "bnb"):
        exact = sequence_exact(*inst, algorithm=algorithm)
        assert (exact.total_wait, exact.order) == (brute.total_wait, brute.order), algorithm
        check_consistent(exact, inst)


@settings(max_examples=80, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, ENUMERATION_LIMIT),
    st.integers(1, 40),
    st.sampled_from([3, 40, 1500]),
)
def test_same_size_is_sequence_taxi_by_taxi(seed, n, jobs, hi) -> None:
    """Many taxis' jobs of n passengers at once: per taxi the order and total wait `sequence`
    gives (ties likely with small travel times), also across chunks of the array passes."""
    rng = np.random.default_rng(seed)
    zones = int(rng.integers(1, 6))
    tt = rng.integers(0, hi, (zones, zones))
    start, t0 = rng.integers(0, zones, jobs), rng.integers(0, 600, jobs)
    o, d = rng.integers(0, zones, (jobs, n)), rng.integers(0, zones, (jobs, n))
    r = rng.integers(0, 1200, (jobs, n))
    orders, waits = sequence_same_size(start, t0, o, d, r, tt)
    for k in range(jobs):
        want = sequence(int(start[k]), int(t0[k]), o[k], d[k], r[k], tt)
        assert (tuple(orders[k].tolist()), int(waits[k])) == (want.order, want.total_wait)


def test_same_size_chunks_and_refusals(monkeypatch) -> None:
    import modevolve.dispatch.sequencing as seq

    rng = np.random.default_rng(5)
    o, d = rng.integers(0, 3, (50, 4)), rng.integers(0, 3, (50, 4))
    r = rng.integers(0, 900, (50, 4))
    start, t0 = rng.integers(0, 3, 50), rng.integers(0, 300, 50)
    whole = sequence_same_size(start, t0, o, d, r, TT3)
    monkeypatch.setattr(seq, "_ENUMERATION_CHUNK", 24 * 7)  # 7 taxis a pass, the last of 1
    parts = sequence_same_size(start, t0, o, d, r, TT3)
    assert all((a == b).all() for a, b in zip(whole, parts, strict=True))
    big = np.zeros((1, ENUMERATION_LIMIT + 1), dtype=np.int64)
    with pytest.raises(ValueError, match="limited to n <= 6"):
        sequence_same_size(start[:1], t0[:1], big, big, big, TT3)
    with pytest.raises(ValueError, match="non-negative"):
        sequence_same_size(start, t0, o, d, r, TT3 - 60)


def test_exact_equals_brute_force_nyc_like() -> None:
    rng = np.random.default_rng(11)
    for n in (5, 6, 7):
        for _ in range(3):
            inst = nyc_like(rng, n)
            brute = sequence_brute_force(*inst)
            assert sequence_exact(*inst, algorithm="dp").order == brute.order
            assert sequence_exact(*inst, algorithm="bnb").order == brute.order


@settings(max_examples=8, deadline=None)
@given(instances(n_min=2, n_max=5))
def test_exact_equals_milp(inst) -> None:
    milp = sequence_milp(*inst)
    exact = sequence_exact(*inst)
    assert milp.total_wait == exact.total_wait
    check_consistent(milp, inst)


def test_exact_equals_milp_six() -> None:
    rng = np.random.default_rng(8)
    tt = rng.integers(0, 120, (6, 6))
    np.fill_diagonal(tt, 0)
    inst = (2, 50, [0, 1, 2, 3, 4, 5], [3, 4, 5, 0, 1, 1], [0, 100, 200, 900, 50, 400], tt)
    assert sequence_milp(*inst).total_wait == sequence_exact(*inst).total_wait


@settings(max_examples=60, deadline=None)
@given(instances(n_max=9), st.randoms(use_true_random=False))
def test_local_search_valid_and_not_worse(inst, rnd) -> None:
    o, r = inst[2], inst[4]
    initial = list(range(len(o)))
    rnd.shuffle(initial)
    res = sequence_local_search(*inst, initial=initial)
    check_consistent(res, inst)
    assert res.method == "local-search"
    assert res.total_wait <= evaluate_order(*inst, initial).total_wait
    by_request = sorted(range(len(o)), key=lambda j: (r[j], j))
    default = sequence_local_search(*inst)
    assert default.total_wait <= evaluate_order(*inst, by_request).total_wait
    if len(o) <= 7:
        assert default.total_wait >= sequence_exact(*inst).total_wait


def test_local_search_large_and_near_exact() -> None:
    rng = np.random.default_rng(5)
    gaps = []
    for _ in range(5):
        inst = nyc_like(rng, 10)
        ls, ex = sequence_local_search(*inst), sequence_exact(*inst)
        check_consistent(ls, inst)
        gaps.append(ls.total_wait / ex.total_wait - 1)
    assert min(gaps) >= 0 and max(gaps) < 0.15
    big = nyc_like(rng, 25)
    res = sequence(*big)
    assert res.method == "local-search"
    check_consistent(res, big)


def test_a_huge_queue_is_sequenced_by_the_construction() -> None:
    # A degenerate objective can queue a whole step on one taxi; the full neighbourhood would
    # take minutes per call there (O(n^2) moves of n entries, hundreds of rounds).
    rng = np.random.default_rng(11)
    edge = nyc_like(rng, LOCAL_SEARCH_LIMIT)
    assert sequence(*edge).method == "local-search"
    huge = nyc_like(rng, 300)
    res = sequence(*huge)
    assert res.method == "construction"
    check_consistent(res, huge)
    r = huge[4]
    by_request = sorted(range(300), key=lambda j: (int(r[j]), j))
    assert res.total_wait <= evaluate_order(*huge, by_request).total_wait


def test_local_search_restarts_from_taxi_start() -> None:
    # A route evaluated without resetting the start time/position would report a different
    # wait than evaluate_order; check every neighbour move result matches a fresh evaluation.
    rng = np.random.default_rng(9)
    inst = nyc_like(rng, 9)
    for initial in itertools.islice(itertools.permutations(range(9)), 0, 400, 97):
        res = sequence_local_search(*inst, initial=initial, max_rounds=1)
        check_consistent(res, inst)


def test_deterministic_and_input_types() -> None:
    inst = nyc_like(np.random.default_rng(7), 11)
    start, t0, o, d, r, tt = inst
    first = sequence(*inst)
    assert sequence(*inst) == first
    as_lists = sequence(start, t0, o.tolist(), d.tolist(), r.tolist(), tt.tolist())
    assert as_lists == first
    ls = sequence_local_search(*inst)
    assert sequence_local_search(*inst) == ls
    assert all(type(v) is int for v in (*first.order, *first.pickup, first.total_wait))


def test_exact_on_nyc_matrix() -> None:
    from modevolve.cities import load_city

    tt = load_city("nyc").tt
    rng = np.random.default_rng(2)
    for n in (9, 12):
        o, d, r = rng.integers(0, 19, n), rng.integers(0, 19, n), rng.integers(0, 1200, n)
        ex = sequence_exact(3, 100, o, d, r, tt)
        check_consistent(ex, (3, 100, o, d, r, tt))
        assert ex.total_wait <= sequence_local_search(3, 100, o, d, r, tt).total_wait


@pytest.mark.parametrize("workers,min_work", [(1, 0.3), (2, 0.0), (2, 0.3)])
def test_sequence_many_matches_serial(workers, min_work) -> None:
    rng = np.random.default_rng(4)
    tt = nyc_like(rng, 0)[-1]
    jobs = []
    for n in (0, 1, 3, 6, 9, 14):
        s, t0, o, d, r, _ = nyc_like(rng, n)
        jobs.append(SequenceJob(s, t0, o, d, r))
    got = sequence_many(jobs, tt, workers=workers, min_pool_work_s=min_work)
    assert got == [sequence(j.start, j.t0, j.origins, j.dests, j.requests, tt) for j in jobs]


def test_invalid_inputs() -> None:
    with pytest.raises(ValueError, match="permutation"):
        evaluate_order(0, 0, [1, 2], [2, 1], [0, 0], TT3, [0, 0])
    with pytest.raises(ValueError, match="lengths"):
        sequence(0, 0, [1, 2], [2], [0, 0], TT3)
    with pytest.raises(ValueError, match="out of range"):
        sequence(0, 0, [3], [2], [0], TT3)
    with pytest.raises(ValueError, match="out of range"):
        sequence(-1, 0, [1], [2], [0], TT3)
    with pytest.raises(ValueError, match="algorithm"):
        sequence_exact(0, 0, [1], [2], [0], TT3, algorithm="magic")
    with pytest.raises(ValueError, match="brute force"):
        sequence_brute_force(0, 0, [1] * 11, [2] * 11, [0] * 11, TT3)
