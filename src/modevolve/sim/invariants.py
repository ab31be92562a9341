"""Checks that a finished run is physically and logically valid (used by tests and `--check`)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable

from modevolve.sim.metrics import Move, PassengerRecord, SimResult


def check_invariants(result: SimResult) -> list[str]:
    """Return the violated invariants (empty when valid).

    Every request is assigned (re-planning may reassign it before its pickup starts), then picked up
    and dropped off exactly once by the taxi it was last assigned to, not before
    its request time; ride and empty-drive durations respect the travel-time matrix; a vehicle
    carries one passenger at a time and its consecutive legs respect travel times. A repositioning
    move starts where the taxi is, once it is free, and takes its travel time (no teleporting).
    """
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
