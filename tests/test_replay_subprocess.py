"""Replays are never silently different from their run, and a refused objective is never a result
(issue 26), tested with the installed `modevolve` as a user runs it.

- A steps folder (`RUN_DIR/best/steps`) carries `replay.json`; copied anywhere, `simulate
  --objective STEPS` replays its run exactly (total wait == the run's best fitness) with its
  semantics, preset, interval and scenario; an option that contradicts it is exit 2 naming both.
- `simulate --objective FILE` with an objective the checker refuses, of any verdict kind, is exit 2
  with the verdict in one line, never the default objective's wait.
- `--replay RUN_DIR` plays back exactly the answers the run's individuals recorded.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tests.test_cli_subprocess import SCRIPT, _env, one_line_error, run

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")

TINY = ["--proposer", "offline", "--population", "2", "--iterations", "1", "--workers", "1"]
#: name -> (scenario options, method options): a run in online semantics, one with the best
#: preset (level 1 in rounds).
RUNS = {
    "online": (["--scenario", "P12_C4_T600", "--seed", "3"], ["--semantics", "online"]),
    "best": (["--city", "chicago", "--scenario", "P20_C6_T900"], ["--preset", "best"]),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The two tiny evolutions' run directories (seconds each)."""
    root = tmp_path_factory.mktemp("runs")
    env = _env(MODEVOLVE_CACHE=str(root / "cache"))
    out = {}
    for name, (where, how) in RUNS.items():
        proc = run("evolve", *where, *how, *TINY, "--run-dir", str(root / name), cwd=root, env=env)
        assert proc.returncode == 0, proc.stderr
        out[name] = root / name
    return out


def _fitness(run_dir: Path) -> float:
    return float(json.loads((run_dir / "summary.json").read_text())["best_fitness"])


def _replay(steps: Path, *opts: str, cwd: Path) -> tuple[dict, str]:
    out = cwd / "replay.json"
    out.unlink(missing_ok=True)
    proc = run("simulate", "--objective", str(steps), *opts, "--json", str(out), cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text()), proc.stdout


@pytest.mark.parametrize("name", sorted(RUNS))
def test_copied_steps_folder_replays_its_run_exactly(
    runs: dict[str, Path], name: str, tmp_path: Path
) -> None:
    steps = shutil.copytree(runs[name] / "best" / "steps", tmp_path / "elsewhere" / "steps")
    manifest = json.loads((steps / "replay.json").read_text())
    assert manifest["best_fitness"] == _fitness(runs[name])
    assert (manifest["semantics"], manifest["preset"]) == (
        ("online", "paper") if name == "online" else ("paper", "best")
    )
    assert manifest["interval"] == (30 if name == "online" else 300)
    got, stdout = _replay(steps, cwd=tmp_path)
    assert got["total_wait_s"] == _fitness(runs[name])
    assert got["semantics"] == manifest["semantics"]
    assert "replaying" in stdout and "differs" not in stdout
    # without its manifest (and no run around it) the folder replays differently: what it fixes
    (steps / "replay.json").unlink()
    bare, _ = _replay(steps, *RUNS[name][0], cwd=tmp_path)
    assert bare["total_wait_s"] != _fitness(runs[name])


def test_options_that_agree_are_fine_and_contradicting_ones_exit_2(
    runs: dict[str, Path], tmp_path: Path
) -> None:
    steps = shutil.copytree(runs["online"] / "best" / "steps", tmp_path / "steps")
    agree = [
        "--semantics",
        "online",
        "--interval",
        "30",
        "--scenario",
        "P12_C4_T600",
        "--seed",
        "3",
    ]
    got, _ = _replay(steps, *agree, cwd=tmp_path)
    assert got["total_wait_s"] == _fitness(runs["online"])
    cases = {
        ("--semantics", "paper"): ("--semantics paper", "semantics online"),
        ("--preset", "best"): ("--preset best", "preset paper"),
        ("--interval", "60"): ("--interval 60", "interval 30"),
        ("--scenario", "S2"): ("--scenario S2", "P12_C4_T600", "S2 P65_C80_T600"),
        ("--city", "chicago"): ("--city chicago", "chicago P12_C4_T600", "nyc P12_C4_T600"),
        ("--seed", "4"): ("--seed 4", "fingerprint"),
    }
    for opts, needles in cases.items():
        proc = run("simulate", "--objective", str(steps), *opts, cwd=tmp_path)
        one_line_error(proc, 2, *needles, "replay.json")
        assert "mean wait" not in proc.stdout


def test_old_steps_folder_falls_back_to_its_run_config(
    runs: dict[str, Path], tmp_path: Path
) -> None:
    old = shutil.copytree(runs["best"], tmp_path / "old-run")
    (old / "best" / "steps" / "replay.json").unlink()
    got, stdout = _replay(old / "best" / "steps", cwd=tmp_path)
    assert got["total_wait_s"] == _fitness(runs["best"])
    assert "config.json" in stdout
    proc = run(
        "simulate", "--objective", str(old / "best" / "steps"), "--preset", "paper", cwd=tmp_path
    )
    one_line_error(proc, 2, "--preset paper", "preset best", "config.json")


def test_broken_manifest_is_one_line(runs: dict[str, Path], tmp_path: Path) -> None:
    steps = shutil.copytree(runs["online"] / "best" / "steps", tmp_path / "steps")
    manifest = steps / "replay.json"
    doc = json.loads(manifest.read_text())
    for bad, needle in (
        ({**doc, "semantics": "fast"}, "semantics must be"),
        ({**doc, "interval": -3}, "interval must be"),
        ({k: v for k, v in doc.items() if k != "scenario_hash"}, "lacks scenario_hash"),
        ([1, 2], "must be a JSON object"),
    ):
        manifest.write_text(json.dumps(bad))
        one_line_error(run("simulate", "--objective", str(steps), cwd=tmp_path), 2, needle)
    manifest.write_text("{not json")
    one_line_error(run("simulate", "--objective", str(steps), cwd=tmp_path), 2, "replay.json")


# -- refused objectives -------------------------------------------------------------------------

_END = "    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n"
_VP = "for v in self.taxi for p in self.passenger"
#: One objective per verdict kind the checker gives before or while compiling (`timeout` needs a
#: 30 s build; the dispatcher's policy for it is tested in tests/dispatch/test_fallback_policy.py).
REFUSED = {
    "extraction": ("just words, no code\n", "no objective code"),
    "syntax": ("def dynamic_obj_func(self):\n    obj = (1 +\n", "syntax"),
    "forbidden": ("def dynamic_obj_func(self):\n    import os\n    obj = 0\n" + _END, "forbidden"),
    "unknown_name": ("def dynamic_obj_func(self):\n    obj = foo + 1\n" + _END, "unknown_name"),
    "type": ("def dynamic_obj_func(self):\n    obj = len(3)\n" + _END, "type"),
    "nonlinear": (
        f"def dynamic_obj_func(self):\n    obj = 1 / (1 + gb.quicksum(self.y[v, p] {_VP}))\n"
        + _END,
        "nonlinear",
    ),
    "too_large": (
        "def dynamic_obj_func(self):\n    k = 10 ** 10 ** 10\n"
        f"    obj = gb.quicksum(self.y[v, p] * k {_VP})\n" + _END,
        "too_large",
    ),
    "too_large_loops": (
        "def dynamic_obj_func(self):\n    obj = gb.quicksum(self.y[v, p] * self.y[w, q] "
        "for v in self.taxi for w in self.taxi for p in self.passenger for q in self.passenger)\n"
        + _END,
        "too_large",
    ),
    "solver": (
        f"def dynamic_obj_func(self):\n    obj = gb.quicksum(self.y[v, p] * 1e308 * 10 {_VP})\n"
        + _END,
        "non-finite",
    ),
    "division_by_zero": (
        f"def dynamic_obj_func(self):\n    obj = gb.quicksum(self.y[v, p] {_VP}) / 0\n" + _END,
        "division by zero",
    ),
    "not_utf8": (b"\xff\xfe d\x00e\x00f\x00", "UTF-8"),
}


@pytest.mark.parametrize("kind", sorted(REFUSED))
def test_refused_objective_file_is_exit_2_with_the_verdict(kind: str, tmp_path: Path) -> None:
    text, needle = REFUSED[kind]
    f = tmp_path / f"{kind}.txt"
    f.write_bytes(text if isinstance(text, bytes) else text.encode())
    proc = run("simulate", "--scenario", "S1", "--objective", str(f), cwd=tmp_path)
    one_line_error(proc, 2, f.name, needle)
    assert "mean wait" not in proc.stdout and "fallbacks" not in proc.stdout


@pytest.mark.parametrize("kind", ["syntax", "too_large", "solver"])
def test_refused_step_file_is_exit_2_naming_the_file(
    runs: dict[str, Path], kind: str, tmp_path: Path
) -> None:
    steps = shutil.copytree(runs["online"] / "best" / "steps", tmp_path / "steps")
    victim = sorted(steps.glob("step_*.txt"))[2]
    victim.write_text(REFUSED[kind][0])
    proc = run("simulate", "--objective", str(steps), cwd=tmp_path)
    one_line_error(proc, 2, str(victim), REFUSED[kind][1])
    assert "mean wait" not in proc.stdout


def test_objective_that_is_accepted_still_simulates(tmp_path: Path) -> None:
    f = tmp_path / "ok.txt"
    f.write_text(
        "def dynamic_obj_func(self):\n    obj = gb.quicksum(self.y[v, p] * "
        f"self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] {_VP})\n" + _END
    )
    proc = run("simulate", "--scenario", "S1", "--objective", str(f), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    row = next(line for line in proc.stdout.splitlines() if "level-1 fallbacks" in line)
    assert row.strip("│ ").split("│")[-1].strip() == "0"


# -- --replay RUN_DIR -----------------------------------------------------------------------------


def test_replay_run_dir_plays_back_its_recorded_answers(
    runs: dict[str, Path], tmp_path: Path
) -> None:
    src = runs["online"]
    again = tmp_path / "again"
    opts = [*RUNS["online"][0], *RUNS["online"][1], *TINY[2:]]
    proc = run(
        "evolve",
        *opts,
        "--proposer",
        "replay",
        "--replay",
        str(src),
        "--run-dir",
        str(again),
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert _fitness(again) == _fitness(src)
    for old, new in zip(
        sorted((src / "individuals").glob("*.json")),
        sorted((again / "individuals").glob("*.json")),
        strict=True,
    ):
        answers = [
            [s["answer"] for s in json.loads(p.read_text())["steps"] if s["queried"]]
            for p in (old, new)
        ]
        assert answers[0] == answers[1]


def test_replay_refuses_what_holds_no_answers(runs: dict[str, Path], tmp_path: Path) -> None:
    empty_run = tmp_path / "empty-run"
    empty_run.mkdir()
    shutil.copy(runs["online"] / "config.json", empty_run / "config.json")
    shutil.copy(runs["online"] / "summary.json", empty_run / "summary.json")
    for source, needle in (
        (empty_run, "no recorded answers"),
        (empty_run / "config.json", "not a recorded answer"),
        (empty_run / "summary.json", "not a recorded answer"),
    ):
        proc = run(
            "evolve",
            "--scenario",
            "P10_C5_T600",
            "--proposer",
            "replay",
            "--replay",
            str(source),
            "--run-dir",
            str(tmp_path / "out"),
            cwd=tmp_path,
        )
        one_line_error(proc, 2, str(source), needle)


def test_step_whose_last_round_was_refused_replays_exactly(tmp_path: Path) -> None:
    """In rounds, an objective that divides by (passengers - 1) prices every round but the last
    (one passenger left: a `type` refusal, that round falls back). The step is an error of the
    run, yet its program was used: the steps folder keeps it, and the replay equals the run."""
    code = (
        "def dynamic_obj_func(self):\n    n = len(self.passenger)\n"
        "    obj = gb.quicksum(self.y[v, p] * (self.taxi[v].arrival_time + self.distMatrix["
        f"self.taxi[v].start_pos][self.passenger[p].origin]) / (n - 1) {_VP})\n" + _END
    )
    answers = tmp_path / "answers.jsonl"
    answers.write_text("".join(json.dumps({"text": code}) + "\n" for _ in range(10)))
    where = ["--scenario", "P20_C4_T600"]
    proc = run(
        "evolve", *where, "--preset", "best", "--proposer", "replay", "--replay", str(answers),
        "--population", "1", "--iterations", "0", "--run-dir", str(tmp_path / "run"), cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 1 and "every one of the" in proc.stderr  # all counted as errors
    steps = sorted((tmp_path / "run" / "best" / "steps").glob("step_*.txt"))
    assert steps and all(s.read_text().startswith("def dynamic_obj_func") for s in steps)
    copy = shutil.copytree(tmp_path / "run" / "best" / "steps", tmp_path / "copy")
    got, _ = _replay(copy, cwd=tmp_path)
    assert got["total_wait_s"] == _fitness(tmp_path / "run") and got["fallbacks"] > 0
    default, _ = _replay(Path("default"), *where, "--preset", "best", cwd=tmp_path)
    assert default["total_wait_s"] != got["total_wait_s"]  # the default in every round differs
