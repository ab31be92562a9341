"""The progress of a long simulation, on stderr (stdout stays the result, JSON included).

Nothing is shown for a run shorter than `DELAY_S`. After that, on a terminal: a bar in simulated
time (hours done of the run's, decision steps per second, elapsed time). Otherwise plain lines:
one per simulated hour for a run of at least `LINES` simulated hours (a day: 24), else one per
tenth of its decision steps; and one every `HEARTBEAT_S` while a single step takes that long (a
large batch to plan). Every plain line starts `simulating: decision step N of M`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from modevolve.sim import watching

#: Seconds a run goes unannounced (short runs and the tests' outputs stay as they are).
DELAY_S = 2.0
#: Plain lines per run (one per tenth of its decision steps) when stderr is not a terminal; a run
#: of at least this many simulated hours gets one line per simulated hour instead.
LINES = 10
#: At most this many seconds between two plain lines.
HEARTBEAT_S = 30.0
HOUR_S = 3600


@contextmanager
def sim_progress(console: Console) -> Iterator[None]:
    """Show the progress of the `simulate` runs in the block on `console` (see the module)."""
    progress = SimProgress(console)
    try:
        with watching(progress):
            yield
    finally:
        progress.close()


def _hours(seconds: float) -> str:
    return f"{seconds / HOUR_S:.1f} h"


class SimProgress:
    """A `modevolve.sim.StepWatcher` that shows progress on `console` once a run has taken
    `delay_s` (a thread of its own wakes up then); `close` ends it and removes a bar."""

    def __init__(
        self, console: Console, delay_s: float = DELAY_S, heartbeat_s: float = HEARTBEAT_S
    ) -> None:
        self.console = console
        self.delay_s = delay_s
        self.heartbeat_s = heartbeat_s
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._bar: Progress | None = None
        self._task: TaskID | None = None
        self._visible = False
        self._t0 = self._last_line = time.perf_counter()
        self._reset(1, 1)

    def _reset(self, n_steps: int, step_s: int) -> None:
        self._n, self._step_s = max(n_steps, 1), max(step_s, 1)
        self._step, self._time_s, self._begun = 0, 0, 0
        self._next_line, self._next_hour_s = 0, 0
        self._hourly = self._n * self._step_s >= LINES * HOUR_S

    @property
    def _total_s(self) -> int:
        """The simulated time of the run's last decision step (its end, as far as steps go)."""
        return (self._n - 1) * self._step_s

    def start(self, n_steps: int, step_s: int) -> None:
        self.close()
        self._t0 = time.perf_counter()
        self._reset(n_steps, step_s)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="modevolve-progress", daemon=True)
        self._thread.start()

    def step(self, step: int, time_s: int) -> None:
        with self._lock:
            self._step, self._time_s = step, time_s
            self._begun += 1
            if not self._visible:
                return
            if self._bar is not None and self._task is not None:
                done, rate = self._fields()
                self._bar.update(self._task, completed=time_s, done=done, rate=rate)
            elif (self._hourly and time_s >= self._next_hour_s) or (
                not self._hourly and step >= self._next_line
            ):
                self._line()

    def _rate(self) -> float:
        """Decision steps begun per second of wall time so far."""
        return self._begun / max(time.perf_counter() - self._t0, 1e-9)

    def _fields(self) -> tuple[str, str]:
        """The bar's texts: simulated hours done, decisions per second."""
        done = f"{_hours(self._time_s)} of {_hours(self._total_s)} simulated"
        return done, f"{self._rate():,.0f} decisions/s"

    def _watch(self) -> None:
        if self._stop.wait(self.delay_s):
            return
        with self._lock:
            self._visible = True
            if self.console.is_terminal:
                self._bar = Progress(
                    TextColumn("simulating"),
                    BarColumn(),
                    TextColumn("{task.fields[done]}, {task.fields[rate]}"),
                    TimeElapsedColumn(),
                    console=self.console,
                    transient=True,
                )
                self._bar.start()
                done, rate = self._fields()
                self._task = self._bar.add_task(
                    "simulate",
                    total=max(self._total_s, 1),
                    completed=self._time_s,
                    done=done,
                    rate=rate,
                )
                return
            self._line()
        while not self._stop.wait(1.0):
            with self._lock:
                if time.perf_counter() - self._last_line >= self.heartbeat_s:
                    self._line()

    def _line(self) -> None:
        """One plain line (the lock held)."""
        step, now = self._step, time.perf_counter()
        self.console.print(
            f"simulating: decision step {step} of {self._n} ({100 * step // self._n}%), "
            f"simulated time {self._time_s} s ({_hours(self._time_s)} of "
            f"{_hours(self._total_s)}), {self._rate():,.0f} decisions/s, "
            f"{now - self._t0:.0f} s so far",
            soft_wrap=True,
            highlight=False,
        )
        self._last_line = now
        part = step * LINES // self._n + 1
        self._next_line = -(-part * self._n // LINES)  # the first step of the next tenth
        self._next_hour_s = (self._time_s // HOUR_S + 1) * HOUR_S

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        with self._lock:
            if self._bar is not None:
                self._bar.stop()
                self._bar = None
            self._visible = False
