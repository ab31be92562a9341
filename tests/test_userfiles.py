"""The defensive readers (`modevolve.userfiles`) and the scenario readers built on them: any bytes,
text or number either reads as a valid value or is a one-line `DataError`, never anything else."""

from __future__ import annotations

import codecs
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from modevolve.errors import DataError, ModevolveError
from modevolve.evolve import load_evolve_settings
from modevolve.scenarios import MAX_HORIZON_S, load_instance
from modevolve.userfiles import decode_text, parse_json, plain, whole_number

NUMBER_TEXT = st.one_of(
    st.integers(-(10**30), 10**30).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=12),
    st.sampled_from(["1e300", "-0", "0x10", "1_000", " 7 ", "nan", "+5", "277.0", "١٢"]),
)


@given(st.binary(max_size=200))
def test_any_bytes_decode_or_say_why(data: bytes) -> None:
    try:
        text = decode_text(data, "f.csv")
    except DataError as e:
        assert str(e).startswith("f.csv") and "\n" not in str(e)
    else:
        assert "\x00" not in text and not text.startswith("\ufeff")


@pytest.mark.parametrize("codec", ["utf-16", "utf-32", "utf-16-le"])
def test_other_unicode_encodings_are_named(codec: str) -> None:
    with pytest.raises(DataError, match="UTF"):
        decode_text("a,b\n1,2\n".encode(codec), "f.csv")


def test_a_utf8_bom_is_dropped() -> None:
    assert decode_text(codecs.BOM_UTF8 + b"a,b\n", "f.csv") == "a,b\n"


@given(NUMBER_TEXT)
def test_a_cell_is_a_whole_number_in_range_or_an_error(text: str) -> None:
    try:
        value = whole_number(text, "f.csv, row 2, column x", 0, 1000)
    except DataError as e:
        assert str(e).startswith("f.csv, row 2, column x: ") and "\n" not in str(e)
    else:
        assert isinstance(value, int) and 0 <= value <= 1000
        assert value == int(float(text))


@given(st.integers(0, 10**18))
def test_whole_numbers_are_read_exactly(n: int) -> None:
    """No float rounding: a 19-digit id reads back as itself (or is out of range)."""
    assert whole_number(str(n), "x", 0, 10**18) == n


@given(st.text(max_size=40))
def test_any_json_text_parses_or_says_why(text: str) -> None:
    try:
        data = parse_json(text, "s.json")
    except DataError as e:
        assert str(e).startswith("s.json") and "\n" not in str(e)
    else:
        assert isinstance(data, dict)


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        (np.float64(-100.0), "-100"),
        (np.int64(7), "7"),
        (np.float32(0.5), "0.5"),
        (float("nan"), "nan"),
        (True, "true"),
        (10**400, "a 401-digit number"),
        ([1], "a list"),
    ],
)
def test_plain_shows_numbers_as_numbers(value: object, shown: str) -> None:
    assert plain(value) == shown


@given(NUMBER_TEXT)
def test_an_instance_arrival_time_reads_or_says_where(tmp_path_factory, text: str) -> None:
    d = tmp_path_factory.mktemp("inst")
    (d / "passengers.csv").write_text(
        f"passenger_id,origin,destination,arrival_time\n0,4,261,{text.replace(',', ';')}\n"
    )
    (d / "taxis.csv").write_text("taxi_id,start_pos,arrival_time\n0,45,0\n")
    try:
        sc = load_instance(d, "nyc")
    except DataError as e:
        assert "passengers.csv" in str(e) and "\n" not in str(e)
    else:
        assert 0 <= sc.requests[0].time < MAX_HORIZON_S <= 7 * 24 * 3600


@given(
    st.sampled_from(["population", "iterations", "hmcr", "par", "temperature", "seed"]),
    st.one_of(
        st.booleans(),
        st.text(max_size=4),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(10**12), 10**12),
    ),
)
def test_evolve_settings_refuse_or_accept_in_range(name: str, value: object) -> None:
    try:
        s = load_evolve_settings(**{name: value})
    except ModevolveError as e:
        msg = str(e)
        flag = f"--{name} "  # the value as the flag gave it, then the rule
        assert msg.startswith(flag) and f": {name}: must be a " in msg, msg
        assert "np." not in msg and "\n" not in msg
    else:
        got = getattr(s, name)
        assert not isinstance(value, bool | str) and got == value
        assert not isinstance(got, float) or math.isfinite(got)


def test_a_toml_file_with_a_bom_reads(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(codecs.BOM_UTF8 + b"[evolve]\npopulation = 3\n")
    assert load_evolve_settings(cfg).population == 3


PASSENGERS = "passenger_id,origin,destination,arrival_time\n0,4,261,10\n"
TAXIS = "taxi_id,start_pos,arrival_time\n0,45,0\n"


def _instance(root: Path, passengers: str = PASSENGERS, taxis: str = TAXIS, meta: str = "") -> Path:
    (root / "passengers.csv").write_text(passengers)
    (root / "taxis.csv").write_text(taxis)
    if meta:
        (root / "scenario.json").write_text(meta)
    return root


@pytest.mark.parametrize(
    ("meta", "needle"),
    [
        ("[]", "expected a JSON object"),
        ("3.5", "expected a JSON object"),
        ("true", "expected a JSON object"),
        ('{"city": "nyc", "horizon": 600', "truncated"),
        ('{"city": "nyc"} trailing', "invalid JSON"),
        ("[" * 100_000, "invalid JSON"),
        ('{"city": "nyc", "horizon": "600"}', "horizon: must be a whole number"),
        ('{"city": "nyc", "horizon": false}', "horizon: must be a whole number"),
        ('{"city": "nyc", "horizon": NaN}', "horizon: must be a whole number"),
        ('{"city": "nyc", "horizon": -600}', "horizon: must be a whole number in [1, 604800]"),
        ('{"city": ["nyc"]}', "city"),
        ('{"city": "nyc", "seed": -1}', "seed: must be a whole number in [0, 4294967295]"),
    ],
)
def test_scenario_json_shapes(tmp_path: Path, meta: str, needle: str) -> None:
    d = _instance(tmp_path, meta=meta)
    with pytest.raises(DataError, match=r"scenario\.json") as info:
        load_instance(d)
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ("evolve = [1, 2]\n", "[evolve] must be a table, got a list"),
        ('evolve = "x"\n', "[evolve] must be a table, got a string"),
        ("[evolve]\npopulation = 2.0\n", "population: must be a whole number in [1, 1000]"),
        ("[evolve]\npopulation = 0\n", "population: must be a whole number in [1, 1000]"),
        ("[evolve]\nworkers = -1\n", "workers: must be a whole number in [0, 1024]"),
        ("[evolve]\ntemperature = -inf\n", "temperature: must be a finite number in [0, 2]"),
        ('[evolve]\nhmcr = "0.5"\n', "hmcr: must be a finite number in [0, 1]"),
        ("[evolve]\nseed = 99999999999999\n", "seed: must be a whole number in [0, "),
        ("[evolve]\nloop = 3\n", "loop"),
        ("[evolve]\npopulation = 2\npopulation = 3\n", "invalid TOML"),
    ],
)
def test_evolve_toml_shapes(tmp_path: Path, toml: str, needle: str) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml)
    with pytest.raises(ModevolveError) as info:
        load_evolve_settings(cfg)
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("taxis", "needle"),
    [
        ("taxi_id,start_pos,arrival_time\n", "taxis.csv: no taxis"),
        ("taxi_id,start_pos\n0,45\n", "missing column(s) arrival_time"),
        ("taxi_id,start_pos,arrival_time\n0,45\n", "row 2: expected 3 fields, got 2"),
        ("taxi_id,start_pos,arrival_time\n0,45,0,9\n", "row 2: expected 3 fields, got 4"),
        ("taxi_id,start_pos,arrival_time\n0,45,604801\n", "row 2, column arrival_time"),
        ("", "the file is empty"),
    ],
)
def test_taxi_file_shapes(tmp_path: Path, taxis: str, needle: str) -> None:
    with pytest.raises(DataError) as info:
        load_instance(_instance(tmp_path, taxis=taxis), "nyc")
    assert needle in str(info.value)
