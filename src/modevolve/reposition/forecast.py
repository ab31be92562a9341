"""Expected requests per origin zone over a window, from what is known before the run: the
city's OD frequency (origin shares), the scenario's size and horizon, and for a day its hourly
demand profile (`modevolve.cities.profile`; a day window `DAY_P.._C.._H07-08` reads the
profile at its real hours, 7 to 8, not from hour 0). It never reads a request's origin or time,
so two instances that differ only in their requests forecast alike (`docs/repositioning.md`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modevolve.cities.profile import demand_profile
from modevolve.scenarios import DAY_NAME, DAY_S, HOUR_S, Scenario, day_window, origin_shares


@dataclass(frozen=True, slots=True)
class DemandForecast:
    """`requests` expected over [0, `horizon`), spread over the zones by `origin_share` (the OD
    frequency's row sums, normalised) and over time uniformly (`hourly` None: the scenario's rate
    P/T) or by a day's 24 `hourly` shares (`requests` is then the whole day's P, of which the
    window [0, horizon) keeps its part; simulated time t is the day's time t + `offset_s`, the
    start of a day window)."""

    origin_share: tuple[float, ...]
    requests: float
    horizon: int
    hourly: tuple[float, ...] | None = None
    offset_s: int = 0

    def share_of(self, start: int, end: int) -> float:
        """The expected fraction of the `requests` with a request time in [start, end)."""
        lo, hi = max(start, 0), min(end, self.horizon)
        if hi <= lo:
            return 0.0
        if self.hourly is None:
            return (hi - lo) / self.horizon
        lo, hi = lo + self.offset_s, hi + self.offset_s
        total = 0.0
        for h in range(lo // HOUR_S, (hi - 1) // HOUR_S + 1):
            a, b = max(lo, h * HOUR_S), min(hi, (h + 1) * HOUR_S)
            total += self.hourly[h % len(self.hourly)] * (b - a) / HOUR_S
        return total

    def expected(self, start: int, end: int) -> np.ndarray:
        """Expected requests per origin zone (by zone index) with a request time in [start, end)."""
        share = np.array(self.origin_share, dtype=np.float64)
        out: np.ndarray = self.requests * self.share_of(start, end) * share
        return out


def forecast_for(scenario: Scenario) -> DemandForecast:
    """The forecast of `scenario`: a day (`DAY_P.._C..`) by its city's profile and its P, any
    other by its rate P/T (P its number of requests, T its horizon)."""
    city = scenario.city
    share = origin_shares(city)
    day = DAY_NAME.match(scenario.label)
    if day is not None:
        profile = demand_profile(city)
        window = day_window(scenario.label)
        offset = window[0] * HOUR_S if window else 0
        horizon = min(scenario.horizon, DAY_S - offset)
        return DemandForecast(share, float(day.group(1)), horizon, profile, offset)
    return DemandForecast(share, float(len(scenario.requests)), scenario.horizon)
