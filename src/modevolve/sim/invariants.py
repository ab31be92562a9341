"""Checks that a finished run is physically and logically valid (used by tests and `--check`)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable

import numpy as np

from modevolve.scenarios import Scenario
from modevolve.sim.metrics import Move, PassengerRecord, SimResult
from modevolve.sim.records import RecordArrays


def check_invariants(result: SimResult) -> list[str]:
    """Return the violated invariants (empty when valid).

    Every request is assigned (re-planning may reassign it before its pickup starts), then picked up
    and dropped off exactly once by the taxi it was last assigned to, not before
    its request time; ride and empty-drive durations respect the travel-time matrix; a vehicle
    carries one passenger at a time and its consecutive legs respect travel times. A repositioning
    move starts where the taxi is, once it is free, and takes its travel time (no teleporting).
    """
    if result.arrays is not None:
        return check_compact(result.scenario, result.arrays, result.moves)
    sc = result.scenario
    city = sc.city
    problems: list[str] = []
    count: dict[tuple[int, str], int] = defaultdict(int)
    who: dict[int, set[int]] = defaultdict(set)
    last_assigned: dict[int, int] = {}
    for e in result.events:
        count[(e.passenger, e.kind)] += 1
        if e.kind == "assigned":
            last_assigned[e.passenger] = e.vehicle
        else:
            who[e.passenger].add(e.vehicle)
    for q in sc.requests:
        if count[(q.id, "assigned")] < 1:
            problems.append(f"passenger {q.id}: never assigned")
        for kind in ("reached_pickup", "picked_up", "dropped_off"):
            if count[(q.id, kind)] != 1:
                problems.append(f"passenger {q.id}: {count[(q.id, kind)]} '{kind}' events")
        if who[q.id] and who[q.id] != {last_assigned.get(q.id)}:
            problems.append(f"passenger {q.id}: served by {sorted(who[q.id])}, not its last taxi")
    by_id = {q.id: q for q in sc.requests}
    start = {v.id: (v.start, v.available) for v in sc.vehicles}
    legs: dict[int, list[PassengerRecord | Move]] = defaultdict(list)
    for move in result.moves:
        legs[move.vehicle].append(move)
    for rec in result.records:
        q = by_id[rec.id]
        if not rec.served:
            problems.append(f"passenger {rec.id}: not served")
            continue
        if len(who[rec.id]) != 1:
            problems.append(f"passenger {rec.id}: handled by vehicles {sorted(who[rec.id])}")
        if rec.pickup < q.time:
            problems.append(f"passenger {rec.id}: picked up at {rec.pickup} before {q.time}")
        if rec.pickup < rec.pickup_arrival:
            problems.append(f"passenger {rec.id}: picked up before the taxi arrived")
        ride = city.travel_seconds(q.origin, q.destination)
        if rec.dropoff - rec.pickup < ride:
            problems.append(f"passenger {rec.id}: ride {rec.dropoff - rec.pickup}s < {ride}s")
        if rec.wait != max(rec.pickup - q.time, 0) or rec.wait < 0:
            problems.append(f"passenger {rec.id}: wait {rec.wait} inconsistent")
        legs[rec.vehicle].append(rec)
    for vid, timeline in legs.items():
        timeline.sort(key=_leg_key)
        zone, free = start[vid]
        for leg in timeline:
            if isinstance(leg, Move):
                problems.extend(_move_problems(leg, zone, free, city.travel_seconds))
                zone, free = leg.destination, leg.arrive
                continue
            need = free + city.travel_seconds(zone, leg.origin)
            if leg.pickup_arrival < need:
                problems.append(
                    f"vehicle {vid}: reached passenger {leg.id} at {leg.pickup_arrival}, "
                    f"earliest possible {need}"
                )
            zone, free = leg.destination, leg.dropoff
    return problems


def _leg_key(leg: PassengerRecord | Move) -> tuple[int, int, int]:
    """A taxi's legs in time order: a move by its arrival, a passenger by its pickup arrival
    (a move that ends when a pickup is reached comes first)."""
    if isinstance(leg, Move):
        return (leg.arrive, 0, leg.depart)
    return (leg.pickup_arrival, 1, leg.dropoff)


def _move_problems(
    move: Move, zone: int, free: int, travel: Callable[[int, int], int]
) -> list[str]:
    where = f"vehicle {move.vehicle}: move at {move.depart}"
    problems = []
    if move.origin != zone:
        problems.append(f"{where} leaves zone {move.origin}, but the taxi is in zone {zone}")
    if move.depart < free:
        problems.append(f"{where} departs before the taxi is free at {free}")
    need = travel(move.origin, move.destination)
    if move.arrive - move.depart != need:
        problems.append(f"{where} takes {move.arrive - move.depart}s, travel time {need}s")
    return problems


def check_compact(sc: Scenario, a: RecordArrays, moves: tuple[Move, ...]) -> list[str]:
    """`check_invariants` for a compact run (`sim.records`): the same invariants, from its
    arrays, with array operations (no object per passenger). A ride recorded twice stands for
    the event log's repeated pickup events."""
    city = sc.city
    idx = city.index
    ids = [q.id for q in sc.requests]
    req = np.array([q.time for q in sc.requests], dtype=np.int64)
    o = np.array([idx[q.origin] for q in sc.requests], dtype=np.int64)
    d = np.array([idx[q.destination] for q in sc.requests], dtype=np.int64)
    problems: list[str] = []

    def each(mask: np.ndarray, say: Callable[[int], str]) -> None:
        problems.extend(say(int(k)) for k in np.flatnonzero(mask))

    each(a.n_assigned < 1, lambda k: f"passenger {ids[k]}: never assigned")
    for k in np.flatnonzero(a.n_finished != 1).tolist():
        for kind in ("reached_pickup", "picked_up", "dropped_off"):
            problems.append(f"passenger {ids[k]}: {a.n_finished[k]} '{kind}' events")
    served = a.served
    each(
        served & (a.vehicle != a.last_assigned),
        lambda k: f"passenger {ids[k]}: served by [{a.vehicle[k]}], not its last taxi",
    )
    each(~served, lambda k: f"passenger {ids[k]}: not served")
    each(
        served & (a.pickup < req),
        lambda k: f"passenger {ids[k]}: picked up at {a.pickup[k]} before {req[k]}",
    )
    each(
        served & (a.pickup < a.pickup_arrival),
        lambda k: f"passenger {ids[k]}: picked up before the taxi arrived",
    )
    ride = city.tt[o, d]
    each(
        served & (a.dropoff - a.pickup < ride),
        lambda k: f"passenger {ids[k]}: ride {a.dropoff[k] - a.pickup[k]}s < {ride[k]}s",
    )
    problems.extend(_compact_legs(sc, a, moves, o, d))
    return problems


def _compact_legs(
    sc: Scenario, a: RecordArrays, moves: tuple[Move, ...], o: np.ndarray, d: np.ndarray
) -> list[str]:
    """Each taxi's legs (passengers and moves) in `_leg_key` order, each checked against where
    and when the previous one left the taxi (its start for the first)."""
    city, idx = sc.city, sc.city.index
    ks = np.flatnonzero(a.served)
    mv = np.array(
        [(m.vehicle, m.arrive, m.depart, idx[m.origin], idx[m.destination]) for m in moves],
        dtype=np.int64,
    ).reshape(-1, 5)
    vehicle = np.concatenate([a.vehicle[ks], mv[:, 0]])
    first = np.concatenate([a.pickup_arrival[ks], mv[:, 1]])  # `_leg_key`
    is_pass = np.concatenate([np.ones(len(ks), bool), np.zeros(len(mv), bool)])
    third = np.concatenate([a.dropoff[ks], mv[:, 2]])
    frm = np.concatenate([o[ks], mv[:, 3]])
    to = np.concatenate([d[ks], mv[:, 4]])
    end = np.concatenate([a.dropoff[ks], mv[:, 1]])
    ready = np.concatenate([a.pickup_arrival[ks], mv[:, 2]])  # reached / departs
    what = np.concatenate([ks, np.arange(len(mv))])
    order = np.lexsort((third, is_pass, first, vehicle))
    vehicle, is_pass, frm, to, end, ready, what = (
        x[order] for x in (vehicle, is_pass, frm, to, end, ready, what)
    )
    vids = np.array([v.id for v in sc.vehicles], dtype=np.int64)
    pos = np.argsort(vids, kind="stable")
    at = pos[np.searchsorted(vids[pos], vehicle)]
    start_zone = np.array([idx[v.start] for v in sc.vehicles], dtype=np.int64)[at]
    start_free = np.array([v.available for v in sc.vehicles], dtype=np.int64)[at]
    new = np.ones(len(vehicle), bool)
    new[1:] = vehicle[1:] != vehicle[:-1]
    zone = np.where(new, start_zone, np.roll(to, 1))
    free = np.where(new, start_free, np.roll(end, 1))
    problems: list[str] = []
    z = city.zone_ids
    need = free + city.tt[zone, frm]
    for i in np.flatnonzero(is_pass & (ready < need)).tolist():
        q = sc.requests[int(what[i])]
        problems.append(
            f"vehicle {vehicle[i]}: reached passenger {q.id} at {ready[i]}, "
            f"earliest possible {need[i]}"
        )
    bad_move = ~is_pass & ((frm != zone) | (ready < free) | (end - ready != city.tt[frm, to]))
    for i in np.flatnonzero(bad_move).tolist():
        move = moves[int(what[i])]
        problems.extend(_move_problems(move, z[zone[i]], int(free[i]), city.travel_seconds))
    return problems
