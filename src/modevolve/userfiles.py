"""Reading the files and values a user hands us, defensively: the one place for each kind.

Text is UTF-8 (a leading UTF-8 BOM, as spreadsheets write it, is accepted); UTF-16/UTF-32,
binary bytes and invalid UTF-8 are refused with the file and line. JSON and TOML must parse and
have the expected shape (an object where an object is expected, a table where a table is).
Whole numbers are parsed exactly and checked against their limits before anything uses them.
Every failure is a `DataError` (one line naming the file, and row and column where they apply),
which the CLI prints without a traceback (exit 2).
"""

from __future__ import annotations

import codecs
import csv
import io
import json
import math
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from modevolve.errors import DataError

#: Byte-order marks of encodings that are not UTF-8 (UTF-32 first: its LE mark starts as UTF-16's).
_FOREIGN_BOMS = (
    (codecs.BOM_UTF32_LE, "UTF-32"),
    (codecs.BOM_UTF32_BE, "UTF-32"),
    (codecs.BOM_UTF16_LE, "UTF-16"),
    (codecs.BOM_UTF16_BE, "UTF-16"),
)
#: A cell longer than this is no number we accept (and `int()` of it would be slow).
_MAX_NUMBER_CHARS = 40


def plain(value: object) -> str:
    """`value` for a message: numbers as plain numbers (never `np.float64(-100.0)`), text quoted."""
    item = getattr(value, "item", None)
    if type(value).__module__ == "numpy" and callable(item):
        value = item()
    if isinstance(value, bool) or value is None:
        return str(value).lower() if value is not None else "null"
    if isinstance(value, float):
        return str(int(value)) if value.is_integer() and abs(value) < 1e16 else repr(value)
    if isinstance(value, int):
        digits = int(abs(value).bit_length() * math.log10(2)) + 1  # str() of a huge int fails
        return str(value) if abs(value) < 10**30 else f"a {digits}-digit number"
    if isinstance(value, str):
        return repr(value if len(value) <= 60 else value[:57] + "...")
    return kind_of(value)


def kind_of(value: object) -> str:
    """The JSON/TOML name of `value`'s type (for "expected an object, got a list")."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, Mapping):
        return "an object"
    return "null" if value is None else type(value).__name__


def decode_text(data: bytes, name: str | Path, final: bool = True) -> str:
    """`data` as UTF-8 text (a UTF-8 BOM dropped); a `DataError` naming `name` otherwise
    (`final=False`: `data` is a prefix, a character cut at its end is fine)."""
    for bom, encoding in _FOREIGN_BOMS:
        if data.startswith(bom):
            raise DataError(f"{name}: the file is {encoding} text; save it as UTF-8")
    data = data.removeprefix(codecs.BOM_UTF8)
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise DataError(
            f"{name}, line {line}: not a text file (a NUL byte at offset {nul}: binary, or "
            "UTF-16 without a BOM); save it as UTF-8 text"
        )
    try:
        return codecs.getincrementaldecoder("utf-8")().decode(data, final=final)
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise DataError(
            f"{name}, line {line}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset "
            f"{e.start}); save the file as UTF-8"
        ) from None


def sniff_text(path: str | Path, size: int = 1 << 16) -> None:
    """Check the start of a large text file (read by another library) as `decode_text` checks a
    whole one: a `DataError` for UTF-16/32, binary bytes or invalid UTF-8 in its first `size`
    bytes (a character cut at the end of that prefix is fine)."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            head = fh.read(size)
    except OSError as e:
        raise DataError(f"{path}: cannot read the file ({e.strerror or e})") from None
    decode_text(head, path, final=len(head) < size)


def read_text(path: str | Path) -> str:
    """A user's text file, decoded as `decode_text` does; unreadable files are a `DataError`."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DataError(f"{path}: cannot read the file: it does not exist") from None
    except IsADirectoryError:
        raise DataError(f"{path}: is a folder, not a file") from None
    except OSError as e:
        raise DataError(f"{path}: cannot read the file ({e.strerror or e})") from None
    return decode_text(data, path)


def parse_json(text: str, name: str | Path, expect: type | None = dict) -> Any:
    """JSON `text` (of file `name`), which must be an object (`expect=dict`), a list or any."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        ended = e.pos >= len(text.rstrip()) or e.msg.startswith("Unterminated")
        cut = " (the file looks truncated)" if ended else ""
        raise DataError(
            f"{name}, line {e.lineno}, column {e.colno}: invalid JSON: {e.msg}{cut}"
        ) from None
    except RecursionError:
        raise DataError(f"{name}: invalid JSON: nested too deeply") from None
    if expect is dict and not isinstance(data, dict):
        raise DataError(f"{name}: expected a JSON object {{...}}, got {kind_of(data)}")
    if expect is list and not isinstance(data, list):
        raise DataError(f"{name}: expected a JSON list [...], got {kind_of(data)}")
    return data


def read_json(path: str | Path, expect: type | None = dict) -> Any:
    """A user's JSON file (see `parse_json`); every failure a `DataError` naming it."""
    return parse_json(read_text(path), path, expect)


def read_toml(path: str | Path) -> dict[str, Any]:
    """A user's TOML file as a dict; unreadable, non-UTF-8 or invalid TOML is a `DataError`."""
    text = read_text(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DataError(f"{path}: invalid TOML: {e}") from None


def toml_table(doc: Mapping[str, Any], name: str, path: str | Path) -> dict[str, Any]:
    """The `[name]` table of a parsed TOML file ({} when absent); a `DataError` if not a table."""
    table = doc.get(name, {})
    if not isinstance(table, dict):
        raise DataError(f"{path}: [{name}] must be a table, got {kind_of(table)} ({plain(table)})")
    return dict(table)


def read_csv(path: str | Path) -> list[list[str]]:
    """A user's CSV file as rows of cells (see `read_text`); a malformed one is a `DataError`."""
    text = read_text(path)
    try:
        return list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as e:
        raise DataError(f"{path}: malformed CSV ({e})") from None


def whole_number(text: str, where: str, low: int, high: int, noun: str = "number") -> int:
    """Cell `text` as an int in [low, high] ("277" and "277.0" alike), parsed exactly; a
    `DataError` starting with `where` (file, row, column) when it is not one (`noun`: what the
    number is, for the message)."""
    t = text.strip()
    if len(t) > _MAX_NUMBER_CHARS:
        raise DataError(f"{where}: {noun} {plain(t)} is out of range (must be {low} to {high})")
    try:
        value = int(t)
    except ValueError:
        value = _whole_float(t, where)
    if value < low and low == 0:
        raise DataError(f"{where}: negative {noun} {t} (must be 0 to {high})")
    if not low <= value <= high:
        raise DataError(f"{where}: {noun} {t} is out of range (must be {low} to {high})")
    return value


def _whole_float(t: str, where: str) -> int:
    """A cell like `277.0` or `2e3` as an int; a `DataError` for anything else."""
    try:
        number = float(t)
    except ValueError:
        raise DataError(f"{where}: {plain(t)} is not a number") from None
    if not math.isfinite(number) or not number.is_integer():
        raise DataError(f"{where}: {plain(t)} is not a whole number")
    return int(number)


def finite_number(text: str, where: str) -> float:
    """Cell `text` as a finite float; a `DataError` starting with `where` otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise DataError(f"{where}: {plain(text.strip())} is not a number") from None
    if not math.isfinite(value):
        raise DataError(f"{where}: {text.strip()} is not a finite number")
    return value


def _field_rule(model: type[BaseModel], field: str) -> str | None:
    """`must be a finite number in [0, 2]`, `must be a whole number >= 1`, ...: the kind and
    range of a number field of `model`; None for other fields."""
    info = model.model_fields.get(field)
    if info is None:
        return None
    types = set(typing.get_args(info.annotation)) or {info.annotation}
    if int in types:
        noun = "a whole number"
    elif float in types:
        noun = "a finite number"
    else:
        return None
    low = high = None
    low_open = high_open = False
    for m in info.metadata:
        for attr, is_low, is_open in (("ge", 1, 0), ("gt", 1, 1), ("le", 0, 0), ("lt", 0, 1)):
            bound = getattr(m, attr, None)
            if bound is None:
                continue
            if is_low:
                low, low_open = bound, bool(is_open)
            else:
                high, high_open = bound, bool(is_open)
    if low is not None and high is not None:
        lb, hb = "(" if low_open else "[", ")" if high_open else "]"
        return f"must be {noun} in {lb}{plain(low)}, {plain(high)}{hb}"
    if low is not None:
        return f"must be {noun} {'>' if low_open else '>='} {plain(low)}"
    if high is not None:
        return f"must be {noun} {'<' if high_open else '<='} {plain(high)}"
    return f"must be {noun}"


def validation_message(
    error: ValidationError,
    model: type[BaseModel],
    prefix: str = "",
    sources: Mapping[str, str] | None = None,
) -> str:
    """A pydantic `error` on settings or file `model` as one line, each problem as
    `SOURCE: FIELD: what is wrong`. `sources[field]` says where a value came from, as given
    (`MODEVOLVE_LLM_TEMPERATURE=5`, `c.toml: [llm] temperature = 5`, `--temperature 5`); a
    field without a source is named after `prefix` and its value shown (`got nan`). A number
    field says its kind and range (a boolean is no whole number); values are plain numbers."""
    parts = []
    for item in error.errors():
        loc = [str(x) for x in item["loc"]]
        msg = str(item["msg"]).removeprefix("Value error, ")
        if not loc:
            parts.append(msg)
            continue
        rule = _field_rule(model, loc[0]) if len(loc) == 1 else None
        source = (sources or {}).get(loc[0])
        head = f"{source}: " if source else (f"{prefix} " if prefix else "")
        got = "" if source else f", got {plain(item.get('input'))}"
        parts.append(f"{head}{'.'.join(loc)}: {rule or msg}{got}")
    return "; ".join(parts)
