"""The installed `modevolve` console script, run as a user runs it: a fresh process per command.

Every error a user can fix must be exit status 2 (1 for "ran, but the result is worthless"),
exactly one line on stderr with the user's text intact, no traceback, and nothing half-written
left behind (or a run left resumable). Ctrl-C is exit 130 with the command that continues it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from modevolve.optional import import_failure

sys.path.insert(0, str(Path(__file__).parent / "llm"))
from fake_server import FakeLLMServer, answer, drop

SCRIPT = Path(sys.executable).with_name("modevolve")
TINY = ["--scenario", "P10_C5_T600", "--population", "2", "--iterations", "1"]

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def _env(**extra: str) -> dict[str, str]:
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith("MODEVOLVE_LLM") and k.lower() not in ("http_proxy", "https_proxy")
    }
    env.update({"NO_PROXY": "127.0.0.1,localhost", "COLUMNS": "100"}, **extra)
    return env


def run(
    *args: str, cwd: Path, env: dict[str, str] | None = None, timeout: float = 120
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(SCRIPT), *args],
        cwd=cwd,
        env=env or _env(),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def one_line_error(proc: subprocess.CompletedProcess[str], code: int, *needles: str) -> str:
    """Assert exit `code`, a single stderr line holding every needle, and no traceback. Plain
    progress lines of a simulation that ran over 2 s before failing (a loaded machine) aside."""
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [s for s in proc.stderr.strip().splitlines() if not s.startswith("simulating: ")]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _ind_files(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "individuals").glob("ind_*.json"))


# -- start-up: only what a command uses is imported ----------------------------------------------

HEAVY = ("openai", "matplotlib", "torch", "polars", "scipy", "modevolve.dispatch")


def _imported_by(code: str, cwd: Path, heavy: tuple[str, ...] = HEAVY) -> list[str]:
    probe = (
        "import atexit, sys\n"
        f"heavy = {heavy!r}\n"
        "atexit.register(lambda: sys.stderr.write('LOADED ' + ' '.join("
        "m for m in heavy if m in sys.modules) + '\\n'))\n" + code
    )
    proc = subprocess.run(
        [sys.executable, "-c", probe], cwd=cwd, env=_env(), capture_output=True, text=True
    )
    line = [s for s in proc.stderr.splitlines() if s.startswith("LOADED")][-1]
    return line.split()[1:]


def test_import_and_help_load_nothing_heavy(tmp_path: Path) -> None:
    assert _imported_by("import modevolve", tmp_path) == []
    cli = "sys.argv = ['modevolve', '--help']\nfrom modevolve.cli import main\nmain()\n"
    assert _imported_by(cli, tmp_path) == []


def test_simulate_loads_no_llm_plot_rl_or_data_stack(tmp_path: Path) -> None:
    cli = "sys.argv = ['modevolve', 'simulate', '--scenario', 'S2']\n"
    cli += "from modevolve.cli import main\nmain()\n"
    loaded = _imported_by(cli, tmp_path)
    assert not {"openai", "matplotlib", "torch", "polars"} & set(loaded)


#: What a simulation loads only where its route needs it (docs/architecture.md; the two-level
#: planner loads the slot assignment's compiled solver, `scipy.optimize._lsap`, when it is made,
#: without the rest of `scipy.optimize`).
ROUTE_ONLY = (
    "scipy.optimize",
    "scipy.optimize._lsap",
    "highspy",
    "modevolve.llm",
    "modevolve.objective_code.interpret",
    "modevolve.solvers.model",
)


def test_simulate_loads_only_what_its_route_needs(tmp_path: Path) -> None:
    run = "from modevolve.cli import main\nmain()\n"
    greedy = "sys.argv = ['modevolve', 'simulate', '--scenario', 'S2', '--method', 'greedy']\n"
    assert _imported_by(greedy + run, tmp_path, ROUTE_ONLY) == []
    two_level = "sys.argv = ['modevolve', 'simulate', '--scenario', 'S2']\n"
    assert _imported_by(two_level + run, tmp_path, ROUTE_ONLY) == ["scipy.optimize._lsap"]


def test_public_names_still_resolve_lazily() -> None:
    import modevolve as mv

    assert callable(mv.evolve) and callable(mv.simulate) and "two-level" in mv.METHODS
    import modevolve.evolve.run  # importing the subpackage must not rebind mv.evolve

    assert callable(mv.evolve)


# -- silent wrong results --------------------------------------------------------------------


def test_resume_in_another_city_is_refused_and_leaves_the_run(tmp_path: Path) -> None:
    ok = run("evolve", "--proposer", "offline", *TINY, "--run-dir", "r", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    before = (tmp_path / "r" / "summary.json").read_text()
    proc = run(
        "evolve", "--proposer", "offline", *TINY, "--run-dir", "r", "--resume",
        "--city", "chicago", cwd=tmp_path,
    )  # fmt: skip
    one_line_error(proc, 2, "cannot resume", "city 'nyc' there, 'chicago' here")
    assert (tmp_path / "r" / "summary.json").read_text() == before
    proc = run(
        "evolve", "--proposer", "offline", "--scenario", "P10_C5_T600", "--population", "3",
        "--iterations", "1", "--semantics", "online", "--run-dir", "r", "--resume", cwd=tmp_path,
    )  # fmt: skip
    one_line_error(proc, 2, "population 2 there, 3 here", "semantics 'paper' there")


def test_resume_with_changed_instance_contents_is_refused(tmp_path: Path) -> None:
    made = run("scenario", "make", "inst", "--scenario", "P10_C5_T600", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    args = ["evolve", "--proposer", "offline", "--scenario", "inst", "--population", "1"]
    args += ["--iterations", "0", "--run-dir", "r"]
    assert run(*args, cwd=tmp_path).returncode == 0
    taxis = tmp_path / "inst" / "taxis.csv"
    rows = taxis.read_text().splitlines()
    head, first = rows[0], rows[1].split(",")
    first[2] = str(int(first[2]) + 60)
    taxis.write_text("\n".join([head, ",".join(first), *rows[2:]]) + "\n")
    one_line_error(run(*args, "--resume", cwd=tmp_path), 2, "different contents")


def test_instance_folder_runs_in_its_own_city(tmp_path: Path) -> None:
    made = run(
        "scenario", "make", "chi", "--city", "chicago", "--scenario", "P10_C5_T600", cwd=tmp_path
    )
    assert made.returncode == 0, made.stderr
    proc = run("simulate", "--scenario", "chi", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "chicago" in proc.stdout
    proc = run("simulate", "--scenario", "chi", "--city", "nyc", cwd=tmp_path)
    one_line_error(proc, 2, "is for city 'chicago'", "--city chicago")
    shown = run("scenario", "show", "chi", cwd=tmp_path)
    assert shown.returncode == 0 and "city: chicago" in shown.stdout


def test_gurobi_backend_without_gurobi_is_an_error(tmp_path: Path) -> None:
    if import_failure("gurobipy") != "not installed":
        pytest.skip("gurobipy is installed")
    proc = run("simulate", "--scenario", "P10_C5_T600", "--backend", "gurobi", cwd=tmp_path)
    one_line_error(proc, 2, "gurobipy, which is not installed", "modevolve[gurobi]", "highs")
    proc = run(
        "simulate", "--scenario", "P10_C5_T600", "--backend", "gurobi", "--objective",
        "first-job-wait", cwd=tmp_path,
    )  # fmt: skip
    one_line_error(proc, 2, "gurobipy, which is not installed")


def test_unreachable_endpoint_stops_in_seconds_before_any_work(tmp_path: Path) -> None:
    env = _env(MODEVOLVE_LLM_BASE_URL="http://127.0.0.1:9/v1", MODEVOLVE_LLM_MODEL="m")
    t0 = time.perf_counter()
    proc = run("evolve", "--proposer", "llm", *TINY, "--run-dir", "r", cwd=tmp_path, env=env)
    assert time.perf_counter() - t0 < 20
    one_line_error(proc, 2, "does not answer", "connection refused", "modevolve llm ping")
    assert not (tmp_path / "r").exists()


def _valid_answer() -> str:
    from modevolve.prompts import DEFAULT_OBJECTIVE_CODE

    return json.dumps({"obj_description": "the default", "obj_code": DEFAULT_OBJECTIVE_CODE})


def test_endpoint_lost_mid_run_stops_resumably(tmp_path: Path) -> None:
    with FakeLLMServer(default=drop()) as server:
        server.script(answer("pong"))  # the preflight's test request; then the endpoint is lost
        env = _env(
            MODEVOLVE_LLM_BASE_URL=server.base_url,
            MODEVOLVE_LLM_MODEL="fake-model",
            MODEVOLVE_LLM_MAX_RETRIES="0",
        )
        args = ["evolve", "--proposer", "llm", *TINY, "--workers", "1", "--run-dir", "r"]
        proc = run(*args, cwd=tmp_path, env=env)
        one_line_error(proc, 2, "3 calls in a row", "continue with: modevolve evolve", "--resume")
        assert server.chat_count == 1 + 3
        assert (tmp_path / "r" / "config.json").is_file()
        assert not (tmp_path / "r" / "summary.json").exists()
        server.default = answer(_valid_answer())
        done = run(*args, "--resume", cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["evaluations"] == 4 and summary["error_rate"] == 0.0


def test_every_answer_failing_exits_non_zero(tmp_path: Path) -> None:
    with FakeLLMServer(default=answer("I cannot help with that.")) as server:
        env = _env(MODEVOLVE_LLM_BASE_URL=server.base_url, MODEVOLVE_LLM_MODEL="fake-model")
        proc = run("evolve", "--proposer", "llm", *TINY, "--run-dir", "r", cwd=tmp_path, env=env)
    one_line_error(proc, 1, "every one of the", "answers failed", "default objective")
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["error_rate"] == 1.0


# -- errors that lost text or showed tracebacks ----------------------------------------------


def test_user_text_is_printed_verbatim(tmp_path: Path) -> None:
    proc = run("simulate", "--scenario", "[bold]P1_x[/bold]", cwd=tmp_path)
    one_line_error(proc, 2, "'[bold]P1_x[/bold]'")
    proc = run("simulate", "--method", "[llm]", cwd=tmp_path)
    one_line_error(proc, 2, "'[llm]'")


#: A `torch` package that shadows the installed one: missing (ModuleNotFoundError, as when it is
#: not installed) or broken (the OSError of a wheel cut short, which CI once met).
FAKE_TORCH = {
    "missing": "raise ModuleNotFoundError(\"No module named 'torch'\", name='torch')\n",
    "broken": "raise OSError('/x/torch/lib/libtorch_global_deps.so: cannot open shared object')\n",
}


@pytest.mark.parametrize(
    ("kind", "needles"),
    [
        ("missing", ("needs PyTorch (the `rl` extra), which is not installed", "[rl]'")),
        ("broken", ("does not import: OSError", "pip install --force-reinstall torch")),
    ],
)
def test_missing_or_broken_extra_names_the_pip_install(
    tmp_path: Path, kind: str, needles: tuple[str, ...]
) -> None:
    fake = tmp_path / "fake" / "torch"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text(FAKE_TORCH[kind])
    env = _env(PYTHONPATH=str(fake.parent))
    args = ("simulate", "--scenario", "P10_C5_T600", "--method", "rl-seq")
    one_line_error(run(*args, cwd=tmp_path, env=env), 2, "'rl-seq'", *needles)
    out = tmp_path / "bench"
    proc = run(
        "bench", "table1", "--quick", "--method", "rl-seq", "--out", str(out), cwd=tmp_path, env=env
    )
    assert proc.returncode == 0, proc.stderr
    records = [json.loads(f.read_text()) for f in sorted((out / "runs").glob("*.json"))]
    assert records and {r["status"] for r in records} == {"missing"}
    assert all(needles[0] in r["error"] for r in records)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["simulate", "--scenario", "P10_C5_T600", "--json", "."], "is a folder"),
        (["simulate", "--scenario", "P10_C5_T600", "--records", "/proc/nope/x.csv"], "/proc"),
        (["evolve", "--run-dir", "FILE"], "is a file, not a folder"),
        (["evolve", "--proposer", "offline", *TINY, "--json", "."], "is a folder"),
        (["scenario", "make", "FILE"], "is a file, not a folder"),
        (["bench", "table1", "--out", "FILE"], "is a file, not a folder"),
        (["report", "nowhere"], "no such run directory"),
        (["evolve", "--config", "missing.toml"], "missing.toml"),
        (["objective", "check", "FILE"], "is empty"),
        (["simulate", "--scenario", "P10_C5_T600", "--objective", "FILE"], "the file is empty"),
    ],
)
def test_bad_paths_fail_first_in_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    (tmp_path / "FILE").write_text("")
    t0 = time.perf_counter()
    proc = run(*args, cwd=tmp_path)
    assert time.perf_counter() - t0 < 30  # before any work (evolve --json: before evolving)
    one_line_error(proc, 2, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FILE"]  # nothing left behind


def _start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(SCRIPT), *args],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


@pytest.fixture
def interrupted(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], list[str]]]:
    args = ["evolve", "--proposer", "offline", "--scenario", "S2", "--population", "2"]
    args += ["--iterations", "3", "--workers", "2", "--run-dir", "r"]
    proc = _start(args, tmp_path)
    deadline = time.monotonic() + 60
    while not _ind_files(tmp_path / "r") and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    try:
        yield proc, args
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def test_ctrl_c_says_how_to_continue(tmp_path: Path, interrupted) -> None:
    proc, args = interrupted
    out, err = proc.communicate(timeout=60)
    done = _ind_files(tmp_path / "r")
    assert 1 <= len(done) < 8
    line = one_line_error(
        subprocess.CompletedProcess(args, proc.returncode, out, err),
        130,
        f"interrupted after {len(done)} of 8 individuals",
        "continue with: modevolve evolve",
        "--run-dir r --resume",
    )
    again = line.split("continue with: ")[1].split()[1:]
    resumed = run(*again, cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["evaluations"] == 8
    assert f"queries {summary['queries']}" in resumed.stdout  # live counter = summary


def test_piped_progress_is_plain_lines(tmp_path: Path) -> None:
    proc = run("evolve", "--proposer", "offline", *TINY, "--run-dir", "r", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stdout and "\x1b" not in proc.stdout
    gens = [s for s in proc.stdout.splitlines() if s.startswith("generation ")]
    assert [g.split()[1] for g in gens] == ["0/1", "1/1"]


def test_search_baseline_says_it_searched(tmp_path: Path) -> None:
    proc = run(
        "simulate", "--scenario", "P10_C5_T600", "--method", "funsearch", "--proposer",
        "offline", "--json", "out.json", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "funsearch: searched" in proc.stdout
    out = json.loads((tmp_path / "out.json").read_text())
    assert out["wall_s"] >= out["search_wall_s"] > 0


def test_a_bug_is_reported_as_a_bug(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "import modevolve.cli as c, modevolve.scenarios as s\n"
        "s.SUITE = None  # a bug: scenario list fails with AttributeError\n"
        "sys.argv = ['modevolve', 'scenario', 'list']\n"
        "c.main()\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=_env(), capture_output=True, text=True
    )
    assert proc.returncode == 70
    assert "AttributeError" in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("internal error: this is a bug")


def test_static_names_match_the_registries() -> None:
    """The CLI's help lists methods and objectives without importing the solver stack."""
    from modevolve.dispatch.objectives import MANUAL_OBJECTIVES
    from modevolve.dispatch.registry import DISPATCHERS
    from modevolve.registry import MANUAL_OBJECTIVE_NAMES, REGISTRY

    assert dict(DISPATCHERS) == dict(REGISTRY.provided_by("modevolve.dispatch"))
    assert tuple(MANUAL_OBJECTIVES) == MANUAL_OBJECTIVE_NAMES


def test_bench_says_why_runs_are_missing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from typer.testing import CliRunner

    from modevolve.cli import app
    from modevolve.experiments.suites import SUITES
    from tests.experiments._tiny import TINY

    monkeypatch.setitem(SUITES, "tiny", TINY)
    args = ["bench", "tiny", "--out", str(tmp_path), "--executor", "serial", "--no-report"]
    res = CliRunner().invoke(app, args, env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    assert "missing (2 runs): " in res.output and "no-such-method" in res.output


def test_a_success_resets_the_failure_streak() -> None:
    from modevolve.llm import LLMClient, LLMConnectionError, LLMEndpointDown, LLMSettings

    msgs = [{"role": "user", "content": "hi"}]
    with FakeLLMServer() as server:
        server.script(drop(), drop(), answer("ok"), drop(), drop(), drop())
        settings = LLMSettings(base_url=server.base_url, model="fake-model", max_retries=0)
        with LLMClient(settings) as client:
            outcomes = []
            for k in range(7):
                try:
                    client.complete(msgs, sample=k)
                    outcomes.append("ok")
                except LLMEndpointDown:
                    outcomes.append("down")
                except LLMConnectionError:
                    outcomes.append("failed")
        assert server.chat_count == 6  # once down, nothing more is sent
    assert outcomes == ["failed", "failed", "ok", "failed", "failed", "down", "down"]


def test_level1_route_errors_are_one_line(tmp_path: Path) -> None:
    """An unknown --level1 and an explicitly requested route that cannot solve the objective
    are the user's errors (exit 2), never a silent fallback."""
    one_line_error(
        run("simulate", "--scenario", "S2", "--level1", "bogus", cwd=tmp_path), 2, "'bogus'"
    )
    makespan = tmp_path / "makespan.txt"
    makespan.write_text(
        "def dynamic_obj_func(self):\n"
        "    m = gb.max_([gb.quicksum(self.y[v, p] for p in self.passenger) for v in self.taxi])\n"
        "    self.model.setObjective(m, gb.GRB.MINIMIZE)\n",
        encoding="utf-8",
    )
    args = ("simulate", "--scenario", "S2", "--objective", str(makespan))
    one_line_error(run(*args, "--level1", "assignment", cwd=tmp_path), 2, "--level1 assignment")
    ok = run(*args, "--json", "out.json", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    summary = json.loads((tmp_path / "out.json").read_text())
    assert summary["level1_routes"] == {"milp": summary["n_decisions"]}
    assert summary["level1_limited_steps"] == 0 and summary["fallbacks"] == 0


def test_preset_best_is_recorded_and_replays_exactly(tmp_path: Path) -> None:
    """`evolve --preset best` records its preset; `simulate --objective RUN/best/steps` reads
    it back (level 1 in rounds) and reproduces the best individual's mean wait."""
    ev = run(
        "evolve", "--proposer", "offline", "--preset", "best", *TINY,
        "--run-dir", "run", "--json", "ev.json", cwd=tmp_path,
    )  # fmt: skip
    assert ev.returncode == 0, ev.stderr
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["settings"]["preset"] == "best"
    sim = run(
        "simulate", "--scenario", "P10_C5_T600", "--objective", "run/best/steps",
        "--json", "sim.json", cwd=tmp_path,
    )  # fmt: skip
    assert sim.returncode == 0, sim.stderr
    best = json.loads((tmp_path / "ev.json").read_text())["best_mean_wait_min"]
    assert json.loads((tmp_path / "sim.json").read_text())["mean_wait_min"] == best
