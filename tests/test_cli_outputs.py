"""Outputs, run-directory locks, Ctrl-C and long runs, as a user meets them: the installed
`modevolve` in subprocesses. Nothing the user owns is replaced (a device stays a device, a link a
link, a FIFO a FIFO), a second writer of a run directory is refused, a stopped run keeps what
finished, idle time costs nothing and a long simulation says how far it is."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import stat
import subprocess
import threading
import time
from pathlib import Path

import pytest

from modevolve.scenarios import MAX_HORIZON_S
from tests.test_cli_subprocess import SCRIPT, _env, _ind_files, _start, one_line_error, run

SIM = ["simulate", "--scenario", "P10_C5_T600"]

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def _summary_ok(text: str) -> dict:
    data = json.loads(text)
    assert data["scenario"] == "P10_C5_T600" and data["n_served"] == 10
    return data


# -- outputs --------------------------------------------------------------------------------------


def test_a_full_device_is_an_error_and_stays_a_device(tmp_path: Path) -> None:
    for option in ("--json", "--records"):
        proc = run(*SIM, option, "/dev/full", cwd=tmp_path)
        one_line_error(proc, 2, "/dev/full", "No space left on device")
        assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_dev_null_is_written_and_stays_a_device(tmp_path: Path) -> None:
    proc = run(*SIM, "--json", "/dev/null", "--records", "/dev/null", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_dev_stdout_is_written_through_also_when_it_is_a_file(tmp_path: Path) -> None:
    proc = run(*SIM, "--json", "/dev/stdout", cwd=tmp_path)  # stdout: a pipe
    assert proc.returncode == 0, proc.stderr
    _summary_ok(proc.stdout[proc.stdout.index("{") : proc.stdout.rindex("}") + 1])
    out = tmp_path / "out.txt"
    with out.open("w") as fh:  # stdout: a regular file, which must keep the table printed first
        done = subprocess.run(
            [str(SCRIPT), *SIM, "--json", "/dev/stdout"], cwd=tmp_path, env=_env(), stdout=fh
        )
    assert done.returncode == 0
    text = out.read_text()
    assert "mean wait" in text.split("{")[0]
    _summary_ok(text[text.index("{") : text.rindex("}") + 1])


def test_a_symlink_is_written_through_to_its_target(tmp_path: Path) -> None:
    (tmp_path / "data").mkdir()
    real = tmp_path / "data" / "real.json"
    real.write_text("old")
    real.chmod(0o640)
    (tmp_path / "link.json").symlink_to("data/real.json")
    (tmp_path / "dangling.csv").symlink_to("data/new.csv")
    args = ("--json", "link.json", "--records", "dangling.csv")
    proc = run(*SIM, *args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "link.json").is_symlink() and (tmp_path / "dangling.csv").is_symlink()
    _summary_ok(real.read_text())
    assert stat.S_IMODE(real.stat().st_mode) == 0o640  # a replaced file keeps its permissions
    assert (tmp_path / "data" / "new.csv").read_text().startswith("id,")
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["new.csv", "real.json"]


def test_a_fifo_is_written_not_replaced(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    proc = run(*SIM, "--json", str(fifo), cwd=tmp_path, timeout=60)
    reader.join(10)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    _summary_ok(got[0])


def test_a_socket_is_refused_in_one_line_and_kept(tmp_path: Path) -> None:
    sock = socket.socket(socket.AF_UNIX)
    path = tmp_path / "s.sock"
    sock.bind(str(path))
    try:
        proc = run(*SIM, "--json", str(path), cwd=tmp_path)
        one_line_error(proc, 2, str(path), "cannot write")
        assert stat.S_ISSOCK(path.lstat().st_mode)
    finally:
        sock.close()


def test_a_regular_file_is_replaced_whole_and_nothing_else_is_left(tmp_path: Path) -> None:
    (tmp_path / "s.json").write_text("x" * 100_000)
    proc = run(*SIM, "--json", "s.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _summary_ok((tmp_path / "s.json").read_text())
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]  # no temporary file left


# -- run directory locks --------------------------------------------------------------------------

#: 30 individuals of about half a second each on an idle 2-core machine (a run that is still
#: running when checked: the two refused runs beside it take a few seconds under load).
SLOW = ["evolve", "--proposer", "offline", "--scenario", "P300_C30_T1800"]
LONG = [*SLOW, "--population", "2", "--iterations", "14", "--workers", "1", "--run-dir", "r"]
LONG_INDIVIDUALS = 30


def _wait_for(cond, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


@pytest.mark.slow
def test_a_second_writer_is_refused_and_a_killed_run_resumes(tmp_path: Path) -> None:
    first = _start(LONG, tmp_path)
    try:
        _wait_for(lambda: bool(_ind_files(tmp_path / "r")))
        for args in (LONG, [*LONG, "--resume"]):
            proc = run(*args, cwd=tmp_path)
            assert first.poll() is None, "the first run ended before the check"
            one_line_error(proc, 2, "r: this run directory is in use", f"pid {first.pid}")
    finally:
        with contextlib.suppress(ProcessLookupError):  # ended early: the assertion says so
            os.killpg(first.pid, signal.SIGKILL)  # as a kill -9: the kernel drops the lock
        first.wait(30)
    done = len(_ind_files(tmp_path / "r"))
    assert 1 <= done < LONG_INDIVIDUALS
    resumed = run(*LONG, "--resume", cwd=tmp_path, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert (
        json.loads((tmp_path / "r" / "summary.json").read_text())["evaluations"] == LONG_INDIVIDUALS
    )
    assert not (tmp_path / "r" / ".lock").exists()


def test_a_second_bench_in_one_directory_is_refused(tmp_path: Path) -> None:
    args = ["bench", "table1", "--quick", "--out", "b", "--workers", "1", "--no-report"]
    first = _start(args, tmp_path)
    try:
        _wait_for(lambda: (tmp_path / "b" / "suites").is_dir())
        proc = run(*args, cwd=tmp_path)
        assert first.poll() is None, "the first bench ended before the check"
        one_line_error(proc, 2, "b: this bench directory is in use", f"pid {first.pid}")
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(30)


# -- Ctrl-C keeps what finished -------------------------------------------------------------------


def test_ctrl_c_keeps_the_individuals_that_finish_while_it_waits(tmp_path: Path) -> None:
    """Ctrl-C waits for the evaluations in flight; each of them is written, not dropped (before,
    only the one that triggered the stop was on disk)."""
    args = [*SLOW, "--population", "6", "--iterations", "1", "--workers", "2", "--run-dir", "r"]
    proc = _start(args, tmp_path)
    _wait_for(lambda: bool(_ind_files(tmp_path / "r")), timeout=120)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    done = _ind_files(tmp_path / "r")
    assert len(done) >= 3  # the first, and the two (or three) that were running
    one_line_error(
        subprocess.CompletedProcess(args, proc.returncode, out, err),
        130,
        f"interrupted after {len(done)} of 12 individuals",
        "--resume",
    )
    for f in done:
        assert json.loads(f.read_text())["fitness"] is not None


# -- idle time and long runs ----------------------------------------------------------------------


def _instance(folder: Path, times: list[int]) -> Path:
    folder.mkdir()
    rows = ["passenger_id,origin,destination,arrival_time,time_slot"]
    rows += [f"{i},211,13,{t},{t // 300}" for i, t in enumerate(times)]
    (folder / "passengers.csv").write_text("\n".join(rows) + "\n")
    (folder / "taxis.csv").write_text("taxi_id,start_pos,arrival_time\n0,87,0\n1,148,0\n")
    return folder


@pytest.mark.parametrize("semantics", ["paper", "online"])
def test_a_passenger_far_in_the_future_takes_seconds(tmp_path: Path, semantics: str) -> None:
    """Before: every idle decision step was simulated (a passenger at 99999999999 s took 225 s).
    Now a request just inside the one-week limit of request times takes seconds, and one past it
    is refused in one line before anything is simulated."""
    late = MAX_HORIZON_S - 1
    _instance(tmp_path / "far", [432, 323, 411, 526, late])
    t0 = time.perf_counter()
    proc = run(
        "simulate", "--scenario", "far", "--semantics", semantics, "--json", "s.json", cwd=tmp_path
    )
    assert time.perf_counter() - t0 < 30
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["n_served"] == 5 and s["completion_time_s"] > late
    assert proc.stderr == ""  # a quick run shows no progress
    _instance(tmp_path / "beyond", [432, 323, 411, 526, 99_999_999_999])
    proc = run("simulate", "--scenario", "beyond", "--semantics", semantics, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "passengers.csv" in proc.stderr


@pytest.mark.slow
def test_a_long_simulation_says_how_far_it_is(tmp_path: Path) -> None:
    """Piped stderr: plain lines naming the decision step and simulated time; stdout unchanged
    (the JSON summary is clean)."""
    # online: 121 decisions, so that the run outlasts the progress delay on a fast machine too
    args = ["--scenario", "P1000_C100_T3600", "--semantics", "online", "--json", "/dev/stdout"]
    proc = run("simulate", *args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines and all(s.startswith("simulating: decision step ") for s in lines), lines
    assert "simulated time" in lines[0] and "\x1b" not in proc.stderr
    _ = json.loads(proc.stdout[proc.stdout.index("{") : proc.stdout.rindex("}") + 1])
