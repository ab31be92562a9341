"""Bad user files and values, run through the installed `modevolve` as a user runs it.

Each class of bad input (wrong encodings, wrong JSON/TOML shapes, numbers out of range, sizes
beyond the documented limits, odd names in a steps folder, non-finite float options, a closed
stdout) is tried with several cases: each must be exactly one stderr line naming the file (and
row and column where they apply) and what is wrong, exit 2, no traceback.
"""

from __future__ import annotations

import codecs
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.test_cli_subprocess import SCRIPT, _env, one_line_error, run

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")

PASSENGERS = "passenger_id,origin,destination,arrival_time\n0,4,261,10\n1,13,249,120\n"
TAXIS = "taxi_id,start_pos,arrival_time\n0,45,0\n1,232,0\n"


def _instance(root: Path, passengers: str = PASSENGERS, taxis: str = TAXIS) -> Path:
    d = root / "inst"
    d.mkdir(exist_ok=True)
    (d / "passengers.csv").write_text(passengers, encoding="utf-8")
    (d / "taxis.csv").write_text(taxis, encoding="utf-8")
    (d / "scenario.json").write_text('{"city": "nyc", "horizon": 600}\n', encoding="utf-8")
    return d


def _env_cache(tmp_path: Path) -> dict[str, str]:
    return _env(MODEVOLVE_CACHE=str(tmp_path / "cache"))


def _simulate(folder: Path, tmp_path: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return run(
        "simulate", "--scenario", str(folder), *extra, cwd=tmp_path, env=_env_cache(tmp_path)
    )


# -- encodings -------------------------------------------------------------------------------

ENCODINGS = {
    "utf-16": lambda text: text.encode("utf-16"),
    "utf-16-be": lambda text: codecs.BOM_UTF16_BE + text.encode("utf-16-be"),
    "utf-32": lambda text: text.encode("utf-32"),
    "utf-16-no-bom": lambda text: text.encode("utf-16-le"),
    "latin-1": lambda text: (text + "\xe9\n").encode("latin-1"),
    "binary": lambda text: bytes(range(256)) * 3,
}


@pytest.mark.parametrize(
    ("name", "encoding"),
    [
        *(("passengers.csv", e) for e in ENCODINGS),
        ("taxis.csv", "utf-16"),
        ("taxis.csv", "binary"),
        ("scenario.json", "utf-32"),
        ("scenario.json", "latin-1"),
    ],
)
def test_instance_file_in_a_wrong_encoding(tmp_path: Path, name: str, encoding: str) -> None:
    d = _instance(tmp_path)
    f = d / name
    f.write_bytes(ENCODINGS[encoding](f.read_text(encoding="utf-8")))
    line = one_line_error(_simulate(d, tmp_path), 2, name)
    assert "UTF-8" in line


@pytest.mark.parametrize("encoding", ["utf-16", "latin-1"])
def test_config_and_objective_in_a_wrong_encoding(tmp_path: Path, encoding: str) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(ENCODINGS[encoding]("[evolve]\npopulation = 2\n# 0,4 note\n"))
    proc = run("evolve", "--config", str(cfg), "--run-dir", "r", cwd=tmp_path)
    assert "UTF-8" in one_line_error(proc, 2, "c.toml")
    assert not (tmp_path / "r").exists()
    obj = tmp_path / "obj.txt"
    obj.write_bytes(ENCODINGS[encoding]("def dynamic_obj_func(self):\n    return 0,4\n"))
    proc = run("simulate", "--scenario", "S1", "--objective", str(obj), cwd=tmp_path)
    assert "UTF-8" in one_line_error(proc, 2, "obj.txt")


def test_a_utf8_bom_is_accepted(tmp_path: Path) -> None:
    """Spreadsheets write a BOM: the CSVs, scenario.json and a TOML file with one all read."""
    d = _instance(tmp_path)
    for f in d.iterdir():
        f.write_bytes(codecs.BOM_UTF8 + f.read_bytes())
    out = tmp_path / "s.json"
    proc = _simulate(d, tmp_path, "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["n_requests"] == 2
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(codecs.BOM_UTF8 + b"[evolve]\npopulation = 1000000\n")
    one_line_error(run("evolve", "--config", str(cfg), cwd=tmp_path), 2, "population", "1000")


# -- numbers out of range and malformed cells ------------------------------------------------


@pytest.mark.parametrize(
    ("file", "row", "column", "value", "needle"),
    [
        ("passengers.csv", 2, "arrival_time", "1e300", "out of range"),
        ("passengers.csv", 2, "arrival_time", "99999999999", "out of range"),
        ("passengers.csv", 3, "arrival_time", "-5", "negative"),
        ("passengers.csv", 2, "arrival_time", "nan", "not a whole number"),
        ("passengers.csv", 2, "arrival_time", "12.5", "not a whole number"),
        ("passengers.csv", 2, "passenger_id", "12345678901234567890", "out of range"),
        ("taxis.csv", 2, "arrival_time", "1e300", "out of range"),
        ("taxis.csv", 2, "start_pos", "1e30", "out of range"),
    ],
)
def test_a_number_out_of_range_names_file_row_and_column(
    tmp_path: Path, file: str, row: int, column: str, value: str, needle: str
) -> None:
    d = _instance(tmp_path)
    path = d / file
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row - 1].split(",")
    cells[header.index(column)] = value
    lines[row - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    line = one_line_error(_simulate(d, tmp_path), 2, file, f"row {row}", f"column {column}", needle)
    assert "np." not in line


@pytest.mark.parametrize(
    ("passengers", "taxis", "needle"),
    [
        (
            PASSENGERS.replace("arrival_time\n", "arrival_time,origin\n")
            .replace("10\n", "10,13\n")
            .replace("120\n", "120,13\n"),
            TAXIS,
            "passengers.csv, row 1: column(s) origin",
        ),
        (
            PASSENGERS,
            "taxi_id,start_pos,arrival_time,taxi_id\n0,45,0,1\n1,232,0,0\n",
            "taxis.csv, row 1: column(s) taxi_id",
        ),
    ],
)
def test_a_column_given_twice_is_refused(
    tmp_path: Path, passengers: str, taxis: str, needle: str
) -> None:
    """Which of the two columns would be read is a guess, so neither is."""
    d = _instance(tmp_path, passengers, taxis)
    one_line_error(_simulate(d, tmp_path), 2, needle, "more than once")


def test_a_header_only_passengers_file_has_no_requests(tmp_path: Path) -> None:
    d = _instance(tmp_path, passengers="passenger_id,origin,destination,arrival_time\n")
    one_line_error(_simulate(d, tmp_path), 2, "passengers.csv", "no requests")
    one_line_error(
        run("simulate", "--scenario", "P0_C5_T300", cwd=tmp_path), 2, "passengers", "got 0"
    )


# -- JSON shapes -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[1, 2]", "expected a JSON object"),
        ("5", "expected a JSON object"),
        ('{"city": "nyc", "hori', "truncated"),
        ('{"city": "nyc", "horizon": "600"}', "horizon"),
        ('{"city": "nyc", "horizon": true}', "horizon"),
        ('{"city": "nyc", "horizon": 1e300}', "horizon"),
    ],
)
def test_scenario_json_of_a_wrong_shape(tmp_path: Path, text: str, needle: str) -> None:
    d = _instance(tmp_path)
    (d / "scenario.json").write_text(text)
    one_line_error(_simulate(d, tmp_path), 2, "scenario.json", needle)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("run")
    proc = run(
        "evolve",
        *("--scenario", "P10_C5_T600", "--population", "1", "--iterations", "0"),
        *("--proposer", "offline", "--run-dir", "run"),
        cwd=root,
    )
    assert proc.returncode == 0, proc.stderr
    return root / "run"


@pytest.mark.parametrize(
    ("file", "content", "needle"),
    [
        ("summary.json", b'{"scenario": "P10', "truncated"),
        ("summary.json", b"[1, 2]", "expected a JSON object"),
        ("summary.json", "{}".encode("utf-16"), "UTF-16"),
        ("summary.json", None, "best_fitness"),
        ("config.json", b"[", "truncated"),
        ("convergence.csv", b"a,b\n1,2\n", "missing column"),
    ],
)
def test_report_on_a_broken_run_directory(
    tmp_path: Path, finished_run: Path, file: str, content: bytes | None, needle: str
) -> None:
    rd = tmp_path / "run"
    shutil.copytree(finished_run, rd)
    if content is None:  # a field of the wrong type
        doc = json.loads((rd / file).read_text())
        doc["best_fitness"] = "fast"
        content = json.dumps(doc).encode()
    (rd / file).write_bytes(content)
    one_line_error(run("report", str(rd), cwd=tmp_path), 2, file.split("/")[-1], needle)
    assert not (rd / "report.md").exists()


# -- TOML shapes and settings values ------------------------------------------------------------


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ("evolve = 5\n", "[evolve] must be a table"),
        ('llm = "x"\n', "[llm] must be a table"),
        ("[evolve]\npopulation = true\n", "population: must be a whole number"),
        ("[evolve]\nhmcr = nan\n", "[evolve] hmcr = nan: hmcr: must be a finite number in [0, 1]"),
        ("[evolve]\npar = inf\n", "[evolve] par = inf: par: must be a finite number in [0, 1]"),
        ("[evolve]\niterations = -1\n", "iterations: must be a whole number in [0, 10000]"),
        ("[evolve\n", "invalid TOML"),
    ],
)
def test_a_config_file_of_a_wrong_shape(tmp_path: Path, toml: str, needle: str) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml)
    proc = run("evolve", "--config", str(cfg), "--run-dir", "r", cwd=tmp_path)
    line = one_line_error(proc, 2, needle)
    assert "c.toml" in line or "evolve setting" in line
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    ("toml", "flag"),
    [
        ('population = "5"', ["--population", "2"]),
        ("population = {a = 1}", ["--population", "2"]),
        ("hmcr = 2", ["--hmcr", "0.5"]),
        ("iterations = -1", ["--iterations", "1"]),
    ],
)
def test_a_bad_config_value_is_an_error_even_when_a_flag_overrides_it(
    tmp_path: Path, toml: str, flag: list[str]
) -> None:
    """The file would be silently wrong for the next run that does not give the flag."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[evolve]\n{toml}\n")
    proc = run("evolve", "--config", str(cfg), "--run-dir", "r", *flag, cwd=tmp_path)
    line = one_line_error(proc, 2, toml.split(" ")[0])
    assert "c.toml: [evolve] " in line
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    ("option", "value"), [("--hmcr", "nan"), ("--hmcr", "inf"), ("--par", "-inf"), ("--par", "1.5")]
)
def test_a_rate_option_must_be_finite_in_0_1(tmp_path: Path, option: str, value: str) -> None:
    proc = run("evolve", option, value, "--run-dir", "r", cwd=tmp_path)
    one_line_error(proc, 2, option.lstrip("-"), "must be a finite number in [0, 1]")


@pytest.mark.parametrize(
    "args",
    [
        ["prompt", "show", "--operator", "W2", "--fitness", "nan"],
        ["data", "build", "x.csv", "--out", "c", "--max-speed-kmh", "inf"],
    ],
)
def test_other_float_options_must_be_finite(tmp_path: Path, args: list[str]) -> None:
    proc = run(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "must be a finite number" in proc.stderr and "Traceback" not in proc.stderr


# -- scenario sizes, seeds and horizons -------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--scenario", "P1000000_C1_T1"], "passengers must be 1 to 500,000"),
        (["--scenario", "P10_C100000_T300"], "taxis must be 1 to 50,000"),
        (["--scenario", "P10_C5_T99999999"], "horizon (s) must be 1 to 604,800"),
        (["--scenario", "P10_C5_T300", "--seed", "-5"], "--seed must be a whole number in [0"),
        (["--scenario", "S1", "--seed", "-1"], "--seed must be a whole number in [0"),
        (["--scenario", "S1", "--tie-seed", "-1"], "--tie-seed must be a whole number in [0"),
        (["--scenario", "S1", "--horizon", "0"], "--horizon must be 1 to 604800 s"),
    ],
)
def test_sizes_and_seeds_have_limits(tmp_path: Path, args: list[str], needle: str) -> None:
    proc = run("simulate", *args, cwd=tmp_path, timeout=60)
    one_line_error(proc, 2, needle)


@pytest.mark.parametrize("scenario", ["P400000_C1_T1", "P200000_C2_T10", "P500000_C50000_T600"])
def test_a_decision_step_too_large_for_level1_is_refused(tmp_path: Path, scenario: str) -> None:
    """Within the scenario limits, but one step's level-1 problem would need terabytes."""
    proc = run("simulate", "--scenario", scenario, cwd=tmp_path, env=_env_cache(tmp_path))
    one_line_error(proc, 2, "too large for level 1")
    assert "over the limit of 20,000,000" in proc.stderr


def test_an_instance_horizon_beyond_the_limit(tmp_path: Path) -> None:
    d = _instance(tmp_path)
    one_line_error(_simulate(d, tmp_path, "--horizon", "9999999999"), 2, "horizon")


# -- steps folders ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ("step_abc.txt", "odd file name"),
        ("step_1.txt", "odd file name"),
        ("step_0000.txt", "two files for decision step 0"),
    ],
)
def test_a_steps_folder_with_an_odd_file_name(
    tmp_path: Path, finished_run: Path, extra: str, needle: str
) -> None:
    steps = tmp_path / "steps"
    shutil.copytree(finished_run / "best" / "steps", steps)
    shutil.copy(steps / "step_000.txt", steps / extra)
    proc = run("simulate", "--scenario", "P10_C5_T600", "--objective", str(steps), cwd=tmp_path)
    one_line_error(proc, 2, extra, needle)


# -- a closed stdout ---------------------------------------------------------------------------


@pytest.mark.parametrize("args", [["methods"], ["--help"]])
def test_a_closed_stdout_exits_quietly(tmp_path: Path, args: list[str]) -> None:
    """`modevolve ... | head`: no "error: Broken pipe", exit 141 (128 + SIGPIPE) as shells say."""
    proc = subprocess.Popen(
        [str(SCRIPT), *args],
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141
    assert err == ""


# -- city folders: values shown as plain numbers ------------------------------------------------


@pytest.mark.parametrize(("value", "needle"), [("-100", "is -100;"), ("1e12", "is 1000000000000;")])
def test_a_city_value_out_of_range_is_a_plain_number(
    tmp_path: Path, value: str, needle: str
) -> None:
    city = tmp_path / "city"
    src = Path(__file__).parents[1] / "src" / "modevolve" / "cities" / "data" / "nyc"
    city.mkdir()
    for name in ("zones.csv", "travel_time_peak.csv", "od_frequency.csv"):
        shutil.copy(src / name, city / name)
    rows = (city / "travel_time_peak.csv").read_text().splitlines()
    cells = rows[1].split(",")
    cells[2] = value
    rows[1] = ",".join(cells)
    (city / "travel_time_peak.csv").write_text("\n".join(rows) + "\n")
    line = one_line_error(run("city", "show", str(city), cwd=tmp_path), 2, "travel_time_peak.csv")
    assert needle in line and "np.float64" not in line


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"[1]", "expected a JSON object"),
        (b'{"suite": "x", "runs": 5}', "not a suite manifest"),
    ],
)
def test_report_on_a_broken_bench_manifest(tmp_path: Path, content: bytes, needle: str) -> None:
    (tmp_path / "bench" / "suites").mkdir(parents=True)
    (tmp_path / "bench" / "suites" / "table1.json").write_bytes(content)
    proc = run("report", str(tmp_path / "bench"), cwd=tmp_path)
    one_line_error(proc, 2, "table1.json", needle)


# -- LLM cache entries --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "corrupt",
    [
        {"created_at": 5},
        {"created_at": None},
        {"response": []},
        {"response": {"raw_text": "x", "model": "m", "reasoning_content": 3}},
        {"response": {"raw_text": "x", "model": "m", "finish_reason": ["stop"]}},
        {"usage": "none"},
    ],
)
def test_a_cache_entry_of_a_wrong_shape_is_counted_corrupt(
    tmp_path: Path, corrupt: dict[str, object]
) -> None:
    """Valid JSON of the wrong shape next to a good entry: counted, never a traceback."""
    from modevolve.llm.cache import CacheEntry, LLMCache, request_key

    cache = LLMCache(tmp_path / "c")
    for n, extra in enumerate([{}, corrupt]):
        request = {"n": n}
        key = request_key(request)
        doc = CacheEntry(key, request, "answer", None, "m", "stop", 1, 2, 0.5).to_json()
        doc.update(extra)
        path = cache.path_for(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc), encoding="utf-8")
    proc = run("llm", "cache-stats", str(tmp_path / "c"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "entries      1" in proc.stdout and "corrupt      1" in proc.stdout
