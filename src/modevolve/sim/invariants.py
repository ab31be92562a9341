"""Checks that a finished run is physically and logically valid (used by tests and `--check`)."""

from __future__ import annotations

from collections import defaultdict

from modevolve.sim.metrics import PassengerRecord, SimResult


def check_invariants(result: SimResult) -> list[str]:
    """Return the violated invariants (empty when valid).

    Every request is assigned (re-planning may reassign it before its pickup starts), then picked up
    and dropped off exactly once by the taxi it was last assigned to, not before
    its request time; ride and empty-drive durations respect the travel-time matrix; a vehicle
    carries one passenger at a time and its consecutive legs respect travel times.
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
    legs: dict[int, list[PassengerRecord]] = defaultdict(list)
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
    for vid, recs in legs.items():
        recs.sort(key=lambda x: (x.pickup_arrival, x.dropoff))
        zone, free = start[vid]
        for rec in recs:
            need = free + city.travel_seconds(zone, rec.origin)
            if rec.pickup_arrival < need:
                problems.append(
                    f"vehicle {vid}: reached passenger {rec.id} at {rec.pickup_arrival}, "
                    f"earliest possible {need}"
                )
            zone, free = rec.destination, rec.dropoff
    return problems
