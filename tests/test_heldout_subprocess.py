"""Held-out evaluation of the hybrid (issue 22), with the installed `modevolve` as a user runs
it: `evolve --train-seeds/--validate-seeds/--test-seeds --budget` writes the shared summary
keys and spends at most its budget; `simulate --objective RUN_DIR --scenario-seed N` applies
the run's policy to a new instance and gives the scores the run reported; bad sets, budgets and
combinations are exit 2 in one line.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from modevolve.instance_sets import HELD_OUT_KEYS
from tests.test_cli_subprocess import SCRIPT, _env, one_line_error, run

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")

SHAPE = ["--scenario", "P20_C10_T300", "--proposer", "offline", "--workers", "1"]
SETS = ["--train-seeds", "0-1", "--validate-seeds", "2-3", "--test-seeds", "7,5"]


@pytest.fixture(scope="module")
def held(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, Path]:
    """One tiny held-out evolution: 2 training instances, budget 7 (3 candidates x 2)."""
    root = tmp_path_factory.mktemp("held")
    env = _env(MODEVOLVE_CACHE=str(root / "cache"))
    rd, out = root / "run", root / "summary.json"
    args = [*SHAPE, *SETS, "--population", "2", "--budget", "7", "--run-dir", str(rd)]
    proc = run("evolve", *args, "--json", str(out), cwd=root, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "training on 2 instance(s)" in proc.stdout and "test mean" in proc.stdout
    return rd, json.loads(out.read_text()), root


def test_summary_has_the_shared_keys_and_the_budget_is_never_exceeded(held) -> None:
    rd, s, _ = held
    assert set(HELD_OUT_KEYS) <= set(s)
    assert s["evaluations"] == 6 <= s["budget"] == 7  # 3 candidates x 2 instances; 1 unspent
    assert len(list((rd / "individuals").glob("ind_*.json"))) == 3
    assert s["llm_calls"] == 0 and s["sets"] == {
        "train": [0, 1],
        "validate": [2, 3],
        "test": [7, 5],
    }
    assert [t["scenario_seed"] for t in s["test_per_instance"]] == [7, 5]
    tests = [t["mean_wait_min"] for t in s["test_per_instance"]]
    assert s["test_mean_wait_min"] == pytest.approx(sum(tests) / 2)
    assert s["validation_simulations"] == 2 * len(s["validated"]) and s["test_simulations"] == 2
    chosen = min(s["validated"], key=lambda v: v["validate_mean_wait_min"])
    assert s["best_individual"] == chosen["individual"]  # validation picked it
    assert s["validate_mean_wait_min"] == chosen["validate_mean_wait_min"]
    assert s["train_mean_wait_min"] == chosen["train_mean_wait_min"] == s["best_mean_wait_min"]
    config = json.loads((rd / "config.json").read_text())
    assert (
        config["sets"] == s["sets"] and config["budget"] == 7 and config["shape"] == "P20_C10_T300"
    )


def _policy_wait(rd: Path, root: Path, *extra: str) -> float:
    out = root / f"policy{'_'.join(extra)}.json"
    proc = run(
        "simulate", "--objective", str(rd), *extra, "--json", str(out), cwd=root,
        env=_env(MODEVOLVE_CACHE=str(root / "cache")),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "applying the policy of" in proc.stdout
    doc = json.loads(out.read_text())
    assert doc["llm_calls"] == 0 and doc["queries"] > 0
    return float(doc["mean_wait_min"])


def test_the_policy_applies_to_any_instance_and_gives_the_run_s_scores(held) -> None:
    rd, s, root = held
    for t in s["test_per_instance"]:
        assert _policy_wait(rd, root, "--scenario-seed", str(t["scenario_seed"])) == pytest.approx(
            t["mean_wait_min"], abs=1e-12
        )
    best = json.loads((rd / "best" / "individual.json").read_text())
    first = best["instances"][0]
    assert first["scenario_seed"] == 0
    assert _policy_wait(rd, root, "--scenario-seed", "0") == pytest.approx(first["mean_wait_min"])
    new = _policy_wait(rd, root, "--scenario-seed", "40")  # never seen by the run
    assert new > 0
    steps = root / "steps.json"
    proc = run(
        "simulate", "--objective", str(rd / "best" / "steps"), "--json", str(steps), cwd=root,
        env=_env(MODEVOLVE_CACHE=str(root / "cache")),
    )  # fmt: skip
    assert proc.returncode == 0 and "differs" not in proc.stdout, proc.stdout
    assert json.loads(steps.read_text())["mean_wait_min"] == pytest.approx(first["mean_wait_min"])


def test_a_resume_keeps_the_sets(held, tmp_path: Path) -> None:
    rd, _, root = held
    env = _env(MODEVOLVE_CACHE=str(root / "cache"))
    args = [*SHAPE, "--train-seeds", "0-2", "--population", "2", "--budget", "7"]
    proc = run("evolve", *args, "--run-dir", str(rd), "--resume", cwd=root, env=env)
    one_line_error(proc, 2, "holds a different run", "sets")
    again = [*SHAPE, *SETS, "--population", "2", "--budget", "7", "--run-dir", str(rd)]
    proc = run("evolve", *again, "--resume", "--json", str(tmp_path / "s.json"), cwd=root, env=env)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "s.json").read_text())["evaluations"] == 6


def test_scenario_seed_draws_the_shape_s_instance(tmp_path: Path) -> None:
    def wait(*args: str) -> float:
        out = tmp_path / "w.json"
        proc = run("simulate", "--method", "insertion", *args, "--json", str(out), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        return float(json.loads(out.read_text())["mean_wait_min"])

    by_seed = wait("--scenario", "P65_C80_T600", "--seed", "3")
    assert wait("--scenario", "S2", "--scenario-seed", "3") == by_seed
    assert wait("--scenario", "S2", "--scenario-seed", "3", "--seed", "9") == by_seed
    assert wait("--scenario", "S2") != by_seed  # S2 alone: the released instance, as before


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--train-seeds", "4-2"], ["--train-seeds '4-2'", "runs backwards"]),
        (["--train-seeds", "0-x"], ["--train-seeds", "is not a seed"]),
        (["--train-seeds", "0-4", "--test-seeds", "4"], ["share scenario seed(s) 4"]),
        (["--validate-seeds", "1"], ["need --train-seeds"]),
        (["--train-seeds", "0-4", "--budget", "3"], ["--budget 3 cannot score one candidate"]),
        (["--budget", "5", "--iterations", "2"], ["drop --iterations or --budget"]),
        (["--budget", "0"], ["--budget must be at least 1"]),
        (["--train-seeds", "0-1", "--scenario-seed", "3"], ["--scenario-seed picks one"]),
    ],
)
def test_bad_sets_and_budgets_are_one_line(
    tmp_path: Path, args: list[str], needles: list[str]
) -> None:
    proc = run("evolve", *SHAPE, *args, "--run-dir", str(tmp_path / "r"), cwd=tmp_path)
    one_line_error(proc, 2, *needles)
    assert not (tmp_path / "r" / "config.json").exists()


def test_bad_policy_uses_are_one_line(held, tmp_path: Path) -> None:
    rd, _, _ = held
    steps = str(rd / "best" / "steps")
    for args, needles in [
        (["--objective", steps, "--scenario-seed", "3"], ["replays exactly", "RUN_DIR"]),
        (["--objective", str(rd), "--semantics", "online"], ["its semantics is paper"]),
        (["--objective", str(rd), "--city", "chicago"], ["evolved for nyc"]),
        (["--objective", str(rd), "--scenario", str(tmp_path), "--scenario-seed", "1"],
         ["not of an instance folder"]),
    ]:  # fmt: skip
        one_line_error(run("simulate", *args, cwd=tmp_path), 2, *needles)
    plain = tmp_path / "plain"
    proc = run(
        "evolve",
        *SHAPE,
        "--population",
        "1",
        "--iterations",
        "0",
        "--run-dir",
        str(plain),
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "instances" not in json.loads((plain / "individuals" / "ind_00000.json").read_text())
    assert "train_mean_wait_min" not in json.loads((plain / "summary.json").read_text())
    (plain / "best" / "policy.json").unlink()
    one_line_error(
        run("simulate", "--objective", str(plain), cwd=tmp_path), 2, "no best/policy.json"
    )


def test_an_llm_policy_counts_its_calls_and_reuses_the_run_s_answers(tmp_path: Path) -> None:
    from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
    from tests.test_cli_subprocess import FakeLLMServer, answer

    reply = json.dumps({"obj_description": "the default", "obj_code": DEFAULT_OBJECTIVE_CODE})
    with FakeLLMServer(default=answer(reply)) as server:
        env = _env(MODEVOLVE_LLM_BASE_URL=server.base_url, MODEVOLVE_LLM_MODEL="fake-model")
        rd, out = tmp_path / "r", tmp_path / "s.json"
        args = ["--scenario", "P10_C5_T600", "--proposer", "llm", "--workers", "1"]
        args += ["--train-seeds", "0-1", "--test-seeds", "3", "--population", "2"]
        proc = run("evolve", *args, "--budget", "4", "--run-dir", str(rd), "--json", str(out),
                   cwd=tmp_path, env=env)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        s = json.loads(out.read_text())
        assert s["evaluations"] == 4 and s["llm_calls"] > 0 and s["test_llm_calls"] > 0

        def policy(seed: str) -> dict:
            before = server.chat_count
            f = tmp_path / f"p{seed}.json"
            proc = run("simulate", "--objective", str(rd), "--scenario-seed", seed, "--json",
                       str(f), cwd=tmp_path, env=env)  # fmt: skip
            assert proc.returncode == 0, proc.stderr
            doc = json.loads(f.read_text())
            assert server.chat_count - before == doc["llm_calls"]
            return doc

        seen = policy("3")  # the run's test instance: every answer from its reply cache
        assert seen["llm_calls"] == 0 and seen["queries"] > 0
        assert seen["mean_wait_min"] == s["test_per_instance"][0]["mean_wait_min"]
        assert policy("8")["llm_calls"] > 0  # a new instance: new states, new calls, counted
