from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from modevolve.cities import load_city
from modevolve.cities.city import builtin_instance_dir
from modevolve.errors import DataError

DATA = Path(__file__).resolve().parents[1] / "src" / "modevolve" / "cities" / "data"


@pytest.mark.parametrize("name", ["nyc", "chicago"])
def test_builtin_cities_are_valid(name: str) -> None:
    city = load_city(name)
    assert city.n_zones == 19
    assert city.tt.dtype == np.int64
    assert np.all(np.diag(city.tt) == 0)
    assert city.od_frequency.sum() == pytest.approx(1.0)
    off = ~np.eye(19, dtype=bool)
    assert city.tt[off].min() >= 245  # docs/paper-semantics.md: >= 245 s off the diagonal


def test_int_cast_is_truncation(nyc) -> None:
    i, j = nyc.index[4], nyc.index[261]
    assert nyc.travel_time[i, j] == pytest.approx(841.71, abs=0.01)
    assert nyc.tt[i, j] == 841
    assert nyc.travel_seconds(4, 261) == 841


def test_chicago_loop_dominates_od(chicago) -> None:
    s = chicago.stats()
    assert s["od_top_pair"] in {"32->8", "8->32", "32->28", "28->32"}


def _copy_city(tmp_path: Path) -> Path:
    dst = tmp_path / "city"
    shutil.copytree(DATA / "nyc", dst)
    for f in dst.rglob("*"):
        f.chmod(0o644 if f.is_file() else 0o755)
    return dst


def _edit(file: Path, row: int, col: int, value: str) -> None:
    lines = file.read_text().splitlines()
    cells = lines[row].split(",")
    cells[col] = value
    lines[row] = ",".join(cells)
    file.write_text("\n".join(lines) + "\n")


def test_city_folder_loads(tmp_path: Path) -> None:
    city = load_city(_copy_city(tmp_path))
    assert city.name == "city"
    np.testing.assert_array_equal(city.tt, load_city("nyc").tt)


def test_non_number_names_row_and_column(tmp_path: Path) -> None:
    d = _copy_city(tmp_path)
    _edit(d / "travel_time_peak.csv", 3, 5, "abc")
    with pytest.raises(DataError, match=r"travel_time_peak.csv, row 4, column 6.*'abc'"):
        load_city(d)


def test_negative_travel_time(tmp_path: Path) -> None:
    d = _copy_city(tmp_path)
    _edit(d / "travel_time_peak.csv", 2, 1, "-5")
    with pytest.raises(DataError, match="finite and non-negative"):
        load_city(d)


def test_nonzero_diagonal(tmp_path: Path) -> None:
    d = _copy_city(tmp_path)
    _edit(d / "travel_time_peak.csv", 1, 1, "12")
    with pytest.raises(DataError, match="diagonal"):
        load_city(d)


def test_non_square_matrix(tmp_path: Path) -> None:
    d = _copy_city(tmp_path)
    f = d / "travel_time_peak.csv"
    f.write_text("\n".join(f.read_text().splitlines()[:-1]) + "\n")
    with pytest.raises(DataError, match="not square"):
        load_city(d)


def test_unknown_zone_in_matrix(tmp_path: Path) -> None:
    d = _copy_city(tmp_path)
    _edit(d / "od_frequency.csv", 0, 3, "999")
    with pytest.raises(DataError, match="unknown zone 999"):
        load_city(d)


def test_od_is_renormalised(tmp_path: Path) -> None:
    d = _copy_city(tmp_path)
    f = d / "od_frequency.csv"
    lines = f.read_text().splitlines()
    out = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        out.append(",".join([cells[0], *(str(float(c) * 3) for c in cells[1:])]))
    f.write_text("\n".join(out) + "\n")
    assert load_city(d).od_frequency.sum() == pytest.approx(1.0)


def test_unknown_city_name() -> None:
    with pytest.raises(DataError, match="unknown city 'paris'"):
        load_city("paris")


def test_released_instances_shipped() -> None:
    for c in ("nyc", "chicago"):
        assert (builtin_instance_dir(c) / "passengers.csv").is_file()
