"""The paper's reported numbers, transcribed from its LaTeX tables (minutes unless noted).

Keys are this package's method names (`modevolve.registry.REGISTRY`);
`TABLE1` / `TABLE2` give the mean passenger wait on S1..S9 (in order). Bold marks of the paper
are not stored: the reports recompute the best per column.
"""

from __future__ import annotations

SCENARIO_KEYS = ("S1", "S2", "S3", "S4", "S5", "S6", "S7", "S8", "S9")

#: Table 1 (tab:performanceNYC): New York, mean wait (min), scenarios 1..9.
TABLE1: dict[str, tuple[float, ...]] = {
    "distance": (6.51, 14.78, 14.88, 11.42, 24.67, 22.32, 18.09, 34.98, 28.04),
    "distance-utilization": (5.02, 7.38, 7.94, 6.96, 9.07, 9.89, 7.06, 9.24, 11.59),
    "temporal-utilization": (10.09, 8.81, 9.93, 9.74, 11.48, 15.23, 10.97, 13.26, 18.99),
    "default": (3.32, 4.99, 5.77, 4.37, 6.06, 6.72, 5.19, 7.07, 9.27),
    "rl-seq": (3.10, 4.37, 4.90, 4.92, 6.63, 6.59, 7.48, 7.51, 10.35),
    "full-rl": (1.27, 2.35, 3.98, 2.42, 3.80, 4.83, 3.20, 4.78, 6.82),
    "funsearch": (0.77, 1.74, 1.55, 5.29, 2.95, 5.43, 5.78, 5.79, 10.27),
    "eoh": (1.64, 1.58, 2.79, 3.04, 4.68, 5.71, 3.87, 5.55, 8.98),
    "ours": (1.55, 1.37, 2.50, 1.89, 2.59, 4.14, 3.10, 2.25, 4.01),
}

#: Table 2 (tab:performanceCHG): Chicago, mean wait (min), scenarios 1..9.
TABLE2: dict[str, tuple[float, ...]] = {
    "distance": (17.52, 35.87, 47.85, 41.08, 80.96, 121.41, 49.99, 145.14, 102.44),
    "distance-utilization": (11.60, 15.34, 18.35, 15.70, 18.50, 22.77, 19.07, 22.74, 30.38),
    "temporal-utilization": (17.07, 18.15, 16.90, 17.33, 19.74, 23.96, 18.51, 22.09, 26.96),
    "default": (9.54, 13.79, 18.19, 11.81, 16.71, 20.74, 17.21, 20.68, 25.01),
    "rl-seq": (10.94, 10.87, 15.37, 19.27, 18.68, 21.57, 24.02, 24.86, 24.63),
    "full-rl": (10.83, 13.43, 15.40, 12.05, 14.43, 16.50, 14.35, 15.93, 20.03),
    "funsearch": (9.03, 10.70, 10.87, 21.70, 12.82, 15.35, 18.29, 17.42, 21.74),
    "eoh": (10.43, 10.83, 13.05, 13.53, 14.45, 17.16, 15.01, 16.93, 19.79),
    "ours": (8.65, 9.58, 11.30, 8.40, 12.32, 14.96, 10.79, 14.51, 15.37),
}

TABLES: dict[str, dict[str, tuple[float, ...]]] = {"nyc": TABLE1, "chicago": TABLE2}

#: Table 3 (tab:scenario_prompt): composition -> scenario -> (mean, std) over 3 runs (NYC).
ABLATION_SCENARIO_NAMES = ("P50_C30_T300", "P70_C60_T600", "P100_C80_T900", "P130_C80_T1200")
PROMPT_COMPOSITION: dict[str, dict[str, tuple[float, float]]] = {
    "sys+geo+data": {
        "P50_C30_T300": (9.93, 0.00),
        "P70_C60_T600": (5.86, 0.00),
        "P100_C80_T900": (5.29, 0.00),
        "P130_C80_T1200": (6.46, 0.00),
    },
    "sys+geo+model": {
        "P50_C30_T300": (8.72, 0.91),
        "P70_C60_T600": (2.86, 0.29),
        "P100_C80_T900": (3.07, 0.89),
        "P130_C80_T1200": (4.54, 0.36),
    },
    "sys+geo+model+restriction": {
        "P50_C30_T300": (8.16, 1.48),
        "P70_C60_T600": (4.12, 0.83),
        "P100_C80_T900": (2.59, 0.52),
        "P130_C80_T1200": (2.25, 0.05),
    },
}

#: Error-rate table (tab:error_rates), percent at the last iteration: scenario -> composition ->
#: (run 1, run 2, run 3, average).
ERROR_RATES: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "P50_C30_T300": {
        "sys+geo+data": (100.0, 100.0, 100.0, 100.0),
        "sys+geo+model": (0.0, 0.0, 60.0, 20.0),
        "sys+geo+model+restriction": (0.0, 0.0, 0.0, 0.0),
    },
    "P70_C60_T600": {
        "sys+geo+data": (90.0, 100.0, 100.0, 96.7),
        "sys+geo+model": (0.0, 0.0, 0.0, 0.0),
        "sys+geo+model+restriction": (0.0, 0.0, 0.0, 0.0),
    },
    "P100_C80_T900": {
        "sys+geo+data": (100.0, 100.0, 100.0, 100.0),
        "sys+geo+model": (13.3, 60.0, 26.7, 33.3),
        "sys+geo+model+restriction": (0.0, 0.0, 0.0, 0.0),
    },
    "P130_C80_T1200": {
        "sys+geo+data": (100.0, 100.0, 100.0, 100.0),
        "sys+geo+model": (55.0, 25.0, 30.0, 36.7),
        "sys+geo+model+restriction": (0.0, 15.0, 10.0, 8.3),
    },
}

#: Table 4 (tab:query_mechanism), P130_C80_T1200: loop -> (run 1, run 2, run 3, average).
QUERY_MECHANISM: dict[str, tuple[float, float, float, float]] = {
    "open": (4.62, 4.62, 4.62, 4.62),
    "closed": (2.23, 2.31, 2.19, 2.24),
}


def paper_table_value(city: str, method: str, scenario: str) -> float | None:
    """The paper's Table 1/2 value of `method` on `scenario` (S1..S9), if it reports one."""
    row = TABLES.get(city, {}).get(method)
    if row is None or scenario not in SCENARIO_KEYS:
        return None
    return row[SCENARIO_KEYS.index(scenario)]
