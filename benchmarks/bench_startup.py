"""Start-up cost of the command line, against `python -c "import numpy"` in the same run.

Each command runs as a fresh process `--repeat` times (default 7) and the fastest run is kept
(the least disturbed by other load). Targets: `modevolve --help` and `import modevolve` within
2.5x of the numpy import, `modevolve simulate` of NYC S2 (whole process) within 6x.
`import scipy.optimize` is shown as a reference: level 1's linear assignment loads only its
compiled solver (`dispatch.assignment.slot_solver`), not the ~0.4 s of the whole package.
Run by hand: `python benchmarks/bench_startup.py [--repeat N]`.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"modevolve --help": 2.5, 'python -c "import modevolve"': 2.5, "simulate S2": 6.0}


def _script() -> str:
    """The `modevolve` console script of this interpreter's environment."""
    cand = Path(sys.executable).with_name("modevolve")
    if not cand.exists():
        raise SystemExit(f"no console script at {cand}; pip install -e . first")
    return str(cand)


def _fastest(cmd: list[str], repeat: int, cwd: str) -> float:
    env = {**os.environ, "COLUMNS": "100"}
    env.pop("MODEVOLVE_LLM_BASE_URL", None)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, cwd=cwd, env=env, check=False)
        elapsed = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr.decode(errors='replace')}")
        best = min(best, elapsed)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs per command (fastest kept)")
    args = parser.parse_args()
    py, mv = sys.executable, _script()
    commands = {
        'python -c "import numpy"': [py, "-c", "import numpy"],
        'python -c "import modevolve"': [py, "-c", "import modevolve"],
        "modevolve --help": [mv, "--help"],
        "simulate S2": [mv, "simulate", "--city", "nyc", "--scenario", "S2"],
        'python -c "import scipy.optimize"': [py, "-c", "import scipy.optimize"],
    }
    with tempfile.TemporaryDirectory() as cwd:
        times = {name: _fastest(cmd, args.repeat, cwd) for name, cmd in commands.items()}
    base = times['python -c "import numpy"']
    print(f"fastest of {args.repeat} runs each, as fresh processes")
    print(f"{'command':32} {'wall_s':>8} {'x numpy':>8} {'target':>8}  ok")
    for name, sec in times.items():
        ratio = sec / base
        target = TARGETS.get(name)
        mark = "" if target is None else ("yes" if ratio <= target else "NO")
        shown = "-" if target is None else f"{target:.1f}x"
        print(f"{name:32} {sec:8.3f} {ratio:8.2f} {shown:>8}  {mark}")


if __name__ == "__main__":
    main()
