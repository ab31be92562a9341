"""`modevolve.atomic` (the one output writer), `modevolve.dirlock` and the simulation progress."""

from __future__ import annotations

import io
import os
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from rich.console import Console

from modevolve.atomic import OutputError, atomic_open, output_target, write_text_atomic
from modevolve.cli.progress import SimProgress
from modevolve.dirlock import DirLockedError, locked
from modevolve.dispatch import GreedyDispatcher
from modevolve.scenarios import make_scenario
from modevolve.sim import simulate, watching


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "a.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(path) as fh:
        fh.write("half")
        raise RuntimeError("killed mid-write")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_chain_of_links_is_written_through_to_the_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    real = tmp_path / "sub" / "real.txt"
    real.write_text("old")
    (tmp_path / "one").symlink_to("sub/real.txt")
    (tmp_path / "two").symlink_to("one")
    write_text_atomic(tmp_path / "two", "new")
    assert (tmp_path / "two").is_symlink() and (tmp_path / "one").is_symlink()
    assert real.read_text() == "new"
    assert output_target(tmp_path / "two").target == real


def test_folders_and_link_loops_are_refused(tmp_path: Path) -> None:
    (tmp_path / "loop").symlink_to("loop")
    (tmp_path / "dir_link").symlink_to(".")
    for name, why in (("", "is a folder"), ("dir_link", "is a folder"), ("loop", "cannot write")):
        with pytest.raises(OutputError, match=why):
            write_text_atomic(tmp_path / name, "x")


def test_devices_are_written_in_place() -> None:
    write_text_atomic("/dev/null", "x")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert output_target("/dev/null").direct
    with pytest.raises(OutputError, match=r"/dev/full: cannot write \(No space left on device"):
        write_text_atomic("/dev/full", "x" * 100_000)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_a_folder_lock_is_exclusive_across_processes_and_dies_with_its_holder(
    tmp_path: Path,
) -> None:
    holder = textwrap.dedent(
        f"""
        import sys, time
        from modevolve.dirlock import locked
        with locked({str(tmp_path)!r}, "run directory"):
            print("held", flush=True)
            time.sleep(60)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", holder], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
        refused = pytest.raises(DirLockedError, match=rf"in use by .* process \(pid {proc.pid}\)")
        with refused, locked(tmp_path, "run directory"):
            pass
    finally:
        proc.kill()
        proc.wait()
    with locked(tmp_path):  # the kernel released it with the killed holder
        assert (tmp_path / ".lock").read_text().strip() == str(os.getpid())
    assert not (tmp_path / ".lock").exists()


def test_a_forked_child_does_not_keep_the_lock(tmp_path: Path) -> None:
    """A holder killed while its pool workers still run: the workers do not hold the folder."""
    holder = textwrap.dedent(
        f"""
        import os, time
        from modevolve.dirlock import locked
        with locked({str(tmp_path)!r}):
            if os.fork() == 0:  # a pool worker, busy for a while
                time.sleep(20)
                os._exit(0)
            os._exit(0)  # the holder dies without releasing (as kill -9)
        """
    )
    subprocess.run([sys.executable, "-c", holder], check=True, timeout=60)
    assert (tmp_path / ".lock").exists()
    deadline = time.monotonic() + 5  # the worker drops its copy once it is scheduled
    while True:
        try:
            with locked(tmp_path):
                break
        except DirLockedError:
            assert time.monotonic() < deadline, "the forked worker kept the lock"
            time.sleep(0.05)


def _progress_of(force_terminal: bool) -> str:
    out = io.StringIO()
    console = Console(file=out, force_terminal=force_terminal, width=100)
    sc = make_scenario("nyc", 40, 3, 3000, seed=1)
    progress = SimProgress(console, delay_s=0.0)
    with watching(progress):
        simulate(sc, GreedyDispatcher(), "online")
        time.sleep(0.2)
    progress.close()
    return out.getvalue()


def test_progress_is_plain_lines_off_a_terminal() -> None:
    lines = _progress_of(False).splitlines()
    assert 1 <= len(lines) <= 11
    assert all(s.startswith("simulating: decision step ") for s in lines)
    steps = [int(s.split()[3]) for s in lines]
    assert steps == sorted(set(steps))


def test_progress_is_a_bar_on_a_terminal_and_quiet_for_short_runs() -> None:
    assert "simulating" in _progress_of(True)
    out = io.StringIO()
    with watching(SimProgress(Console(file=out), delay_s=60)):
        simulate(make_scenario("nyc", 5, 2, 600, seed=1), GreedyDispatcher())
    assert out.getvalue() == ""
