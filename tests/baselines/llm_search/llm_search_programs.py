"""Programs and a city shared by the LLM-search tests (imported by name: a module called
`conftest` would be whichever conftest another test folder loaded first)."""

from __future__ import annotations

import numpy as np

from modevolve.cities import City


def three_zone_city() -> City:
    """Zones 1, 2, 3 with asymmetric travel times."""
    tt = np.array([[0, 100, 200], [100, 0, 160], [200, 150, 0]], dtype=float)
    return City("tiny", (1, 2, 3), ("A", "B", "C"), tt, np.ones((3, 3)) - np.eye(3), source="test")


def fenced(code: str, thought: str | None = None) -> str:
    """An answer in the EoH format: the idea in braces, then a fenced block."""
    head = f"{{{thought}}}\n\n" if thought is not None else ""
    return f"{head}```python\n{code}```\n"


LATENESS = """def priority(self, v, p):
    taxi = self.taxi[v]
    passenger = self.passenger[p]
    reach = taxi.arrival_time + self.distMatrix[taxi.start_pos][passenger.origin]
    return reach - passenger.arrTime
"""
FIRST_JOB_WAIT = """def priority(self, v, p):
    taxi = self.taxi[v]
    passenger = self.passenger[p]
    reach = taxi.arrival_time + self.distMatrix[taxi.start_pos][passenger.origin]
    return max(reach - passenger.arrTime, 0)
"""
