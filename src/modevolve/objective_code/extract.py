"""Extract the objective code (and its description) from a raw, untrusted LLM answer.

Handles the paper's JSON `{"obj_description": ..., "obj_code": "def dynamic_obj_func(self): ..."}`
bare or inside prose or ``` fences, `<think>` blocks before it (closed, unclosed, or only a closing
tag), JSON with bad escapes or raw newlines in strings, Python-style dicts and triple quotes, a bare
`def dynamic_obj_func(self):` block, and code whose every line carries the same extra indentation.
Everything here is text processing: nothing in the answer is executed.
"""

from __future__ import annotations

import ast
import json
import re
import textwrap
from dataclasses import dataclass

from modevolve.objective_code.allowlist import FUNCTION_NAME
from modevolve.objective_code.verdict import ObjectiveCodeError

#: Answers longer than this are refused before any scanning (think blocks included).
MAX_ANSWER_CHARS = 400_000
#: Descriptions are cut to this many characters.
MAX_DESCRIPTION_CHARS = 4_000

_HINT = (
    'Answer with one JSON object {"obj_description": "<one paragraph>", "obj_code": '
    '"def dynamic_obj_func(self):\\n    ...\\n    self.model.setObjective(objective, '
    'gb.GRB.MINIMIZE)"}.'
)
_THINK_OPEN = re.compile(r"<(think|thinking|reasoning)>", re.IGNORECASE)
_THINK_CLOSE = re.compile(r"</(think|thinking|reasoning)>", re.IGNORECASE)
_KEY = {
    key: re.compile(r"""(["'])""" + key + r"""\1\s*:\s*""")
    for key in ("obj_code", "obj_description")
}
_NEXT_KEY = re.compile(r"""\s*(?:\}|,\s*["'][A-Za-z_]\w*["']\s*:|,?\s*$)""")
#: A valid JSON escape, else (the alternative tried second) a lone backslash.
_ESCAPE_OR_BACKSLASH = re.compile(r"""\\(["\\/bfnrt]|u[0-9a-fA-F]{4})|\\""")
_SIMPLE_ESCAPES = {"n": "\n", "t": "\t", "r": "", '"': '"', "'": "'", "\\": "\\", "/": "/"}
_DEF = re.compile(r"^([ \t]*)def[ \t]+" + FUNCTION_NAME + r"[ \t]*\(", re.MULTILINE)
_ANY_DEF = re.compile(r"^([ \t]*)def[ \t]+\w+[ \t]*\([ \t]*self\b", re.MULTILINE)
_IMPORT_LINE = re.compile(r"^[ \t]*(import[ \t]+\w|from[ \t]+\w[\w.]*[ \t]+import\b)")


@dataclass(frozen=True, slots=True)
class Extracted:
    """The code and description found in an answer, the `format` it came in, and repair notes.

    Formats: `json`, `json_fenced`, `json_in_prose`, `json_repaired`, `python_dict`,
    `def_fenced`, `def_in_prose`.
    """

    code: str
    description: str
    format: str
    notes: tuple[str, ...] = ()


def extract_answer(text: str) -> Extracted:
    """Find the objective code in `text`; raise ObjectiveCodeError (kind extraction) if none."""
    if not isinstance(text, str):
        raise ObjectiveCodeError.of("extraction", f"the answer must be text, not {type(text)}")
    if len(text) > MAX_ANSWER_CHARS:
        raise ObjectiveCodeError.of(
            "too_large",
            f"the answer has {len(text)} characters (limit {MAX_ANSWER_CHARS}); answer briefly.",
        )
    text = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n").replace("\x00", "")
    visible, thought, notes = _split_think(text)
    found = _find(visible)
    if found is None and thought.strip():
        found = _find(thought)
        if found is not None:
            notes.append("objective found inside the reasoning block, not after it")
    if found is None:
        what = "no JSON with an obj_code key and no `def dynamic_obj_func(self):` block"
        raise ObjectiveCodeError.of("extraction", f"The answer contains {what}. {_HINT}")
    code, description, fmt, more = found
    code, fix_notes = _normalise_code(code)
    if not code.strip():
        raise ObjectiveCodeError.of("extraction", f"obj_code is empty. {_HINT}")
    description = description.strip()[:MAX_DESCRIPTION_CHARS]
    return Extracted(code, description, fmt, tuple(notes + more + fix_notes))


def _split_think(text: str) -> tuple[str, str, list[str]]:
    """Split off reasoning blocks: (visible text, reasoning text, notes)."""
    notes: list[str] = []
    thought: list[str] = []
    first_open = _THINK_OPEN.search(text)
    first_close = _THINK_CLOSE.search(text)
    if first_close and (first_open is None or first_close.start() < first_open.start()):
        thought.append(text[: first_close.start()])
        text = text[first_close.end() :]
        notes.append("dropped reasoning before a closing </think> tag")
    visible: list[str] = []
    pos = 0
    while (m := _THINK_OPEN.search(text, pos)) is not None:
        visible.append(text[pos : m.start()])
        close = _THINK_CLOSE.search(text, m.end())
        if close is None:
            thought.append(text[m.end() :])
            notes.append("dropped an unclosed <think> block")
            pos = len(text)
            break
        thought.append(text[m.end() : close.start()])
        notes.append("dropped a <think> block")
        pos = close.end()
    visible.append(text[pos:])
    return "".join(visible), "\n".join(thought), list(dict.fromkeys(notes))


def _fences(text: str) -> list[tuple[str, str]]:
    """Contents of ``` fenced blocks as (language tag, body); an unclosed fence runs to the end."""
    blocks: list[tuple[str, str]] = []
    lang: str | None = None
    body: list[str] = []
    for line in text.split("\n"):
        stripped = line.strip()
        if stripped.startswith("```"):
            if lang is None:
                lang = stripped[3:].strip().lower()
                body = []
                continue
            blocks.append((lang, "\n".join(body)))
            lang = None
            continue
        if lang is not None:
            if stripped.endswith("```"):  # closing fence glued to the last line
                body.append(line[: line.rfind("```")])
                blocks.append((lang, "\n".join(body)))
                lang = None
                continue
            body.append(line)
    if lang is not None and body:
        blocks.append((lang, "\n".join(body)))
    return blocks


Found = tuple[str, str, str, list[str]]


def _find(region: str) -> Found | None:
    if not region.strip():
        return None
    stripped = region.strip()
    if stripped.startswith("{") and stripped.endswith("}"):
        got = _json_object(stripped, 0)
        if got is not None:
            code, desc, fix = got
            return code, desc, fix or "json", []
    fences = _fences(region)
    for _lang, body in reversed(fences):
        if "obj_code" in body:
            got = _json_anywhere(body)
            if got is not None:
                code, desc, fmt = got
                return code, desc, "json_fenced" if fmt == "json_in_prose" else fmt, []
    got = _json_anywhere(region)
    if got is not None:
        return got[0], got[1], got[2], []
    for pattern in (_DEF, _ANY_DEF):
        for _lang, body in reversed(fences):
            block = _def_block(body, pattern)
            if block is not None:
                return block, _prose(region), "def_fenced", []
        block = _def_block(region, pattern)
        if block is not None:
            return block, _prose(region, block), "def_in_prose", []
    for _lang, body in reversed(fences):
        if "setObjective" in body:
            return body, _prose(region), "def_fenced", ["took a fenced block without a def"]
    if "setObjective" in region and _parses(textwrap.dedent(region.strip("\n"))):
        return region, "", "body", ["took the whole answer as the function body"]
    return None


def _parses(code: str) -> bool:
    try:
        ast.parse(code)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return False
    return True


def _json_anywhere(text: str) -> tuple[str, str, str] | None:
    """The last decodable object holding an obj_code key in `text`: (code, description, fmt)."""
    best: tuple[str, str, str] | None = None
    for m in _KEY["obj_code"].finditer(text):
        starts = _brace_positions(text, m.start())
        for start in starts:
            got = _json_object(text, start)
            if got is not None:
                code, desc, fix = got
                best = (code, desc, fix or "json_in_prose")
                break
        else:
            lenient = _lenient_object(text, starts[0] if starts else m.start())
            if lenient is not None:
                best = (lenient[0], lenient[1], "json_repaired")
    return best


def _brace_positions(text: str, before: int, limit: int = 4) -> list[int]:
    out: list[int] = []
    pos = before
    while len(out) < limit:
        pos = text.rfind("{", 0, pos)
        if pos < 0:
            break
        out.append(pos)
    return out


def _json_object(text: str, start: int) -> tuple[str, str, str | None] | None:
    """Decode the object at `start`: (code, description, repair) or None.

    `repair` is None for valid JSON, "json_repaired" for fixed escapes, "python_dict" for a
    Python dict literal."""
    decoder = json.JSONDecoder(strict=False)
    for repaired in (False, True):
        src = text if not repaired else _fix_escapes(text[start:])
        try:
            value, _end = decoder.raw_decode(src, start if not repaired else 0)
        except (ValueError, RecursionError):
            continue
        if isinstance(value, dict) and isinstance(value.get("obj_code"), str):
            fix = "json_repaired" if repaired else None
            return value["obj_code"], _description(value.get("obj_description")), fix
        return None
    got = _python_dict(text, start)
    return None if got is None else (got[0], got[1], "python_dict")


def _description(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    try:
        return json.dumps(value)[:MAX_DESCRIPTION_CHARS]
    except (TypeError, ValueError, RecursionError):
        return ""


def _fix_escapes(text: str) -> str:
    """Double every backslash that does not start a valid JSON escape."""
    return _ESCAPE_OR_BACKSLASH.sub(lambda m: "\\\\" if m.group(0) == "\\" else m.group(0), text)


def _lenient_object(text: str, start: int) -> tuple[str, str] | None:
    """Read the two string values by scanning, for JSON too broken to decode."""
    code = _lenient_value(text, start, "obj_code")
    if code is None:
        return None
    return code, _lenient_value(text, start, "obj_description") or ""


def _lenient_value(text: str, start: int, key: str) -> str | None:
    m = _KEY[key].search(text, start)
    if m is None:
        return None
    pos = m.end()
    for triple in ('"""', "'''"):
        if text.startswith(triple, pos):
            end = text.find(triple, pos + 3)
            return text[pos + 3 : end if end >= 0 else len(text)]
    if pos >= len(text) or text[pos] not in "\"'":
        return None
    quote = text[pos]
    i = pos + 1
    buf: list[str] = []
    while i < len(text):
        c = text[i]
        if c == "\\" and i + 1 < len(text):
            buf.append(text[i : i + 2])
            i += 2
            continue
        if c == quote and _NEXT_KEY.match(text, i + 1) is not None:
            return _unescape("".join(buf))
        buf.append(c)
        i += 1
    return _unescape("".join(buf))


def _unescape(raw: str) -> str:
    """Decode JSON-ish escapes leniently: unknown escapes keep their backslash."""
    out: list[str] = []
    i = 0
    while i < len(raw):
        c = raw[i]
        if c == "\\" and i + 1 < len(raw):
            nxt = raw[i + 1]
            if nxt in _SIMPLE_ESCAPES:
                out.append(_SIMPLE_ESCAPES[nxt])
                i += 2
                continue
            if nxt == "u" and re.fullmatch(r"[0-9a-fA-F]{4}", raw[i + 2 : i + 6]):
                out.append(chr(int(raw[i + 2 : i + 6], 16)))
                i += 6
                continue
        out.append(c)
        i += 1
    return "".join(out)


def _python_dict(text: str, start: int) -> tuple[str, str] | None:
    """A Python dict literal of strings (single or triple quotes), read from its syntax tree."""
    end = start
    for _ in range(8):
        end = text.find("}", end + 1)
        if end < 0 or end - start > 100_000:
            return None
        try:
            node = ast.parse(text[start : end + 1], mode="eval").body
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            continue
        if not isinstance(node, ast.Dict):
            return None
        values: dict[str, str] = {}
        for k, v in zip(node.keys, node.values, strict=True):
            if (
                isinstance(k, ast.Constant)
                and isinstance(v, ast.Constant)
                and isinstance(k.value, str)
                and isinstance(v.value, str)
            ):
                values[k.value] = v.value
        if "obj_code" in values:
            return values["obj_code"], values.get("obj_description", "")
        return None
    return None


def _def_block(text: str, pattern: re.Pattern[str]) -> str | None:
    """The last `def ...(self` block in `text`, with the import lines right above it."""
    matches = list(pattern.finditer(text))
    if not matches:
        return None
    m = matches[-1]
    lines = text[m.start() :].split("\n")
    indent = len(m.group(1).expandtabs(4))
    block = [lines[0]]
    for line in lines[1:]:
        if line.strip() and len(line) - len(line.lstrip()) <= indent and not _closing(line):
            break
        block.append(line)
    above = text[: m.start()].split("\n")[:-1]
    imports: list[str] = []
    for line in reversed(above):
        if _IMPORT_LINE.match(line):
            imports.insert(0, line)
        elif line.strip():
            break
    return "\n".join(imports + block)


def _closing(line: str) -> bool:
    """A line at the def's indentation that still belongs to it (a bracket closing a list)."""
    return line.strip() in {")", "]", "}", "),", "],"}


def _prose(region: str, code: str = "") -> str:
    """The prose of a region (fenced blocks and the code's lines removed) as a description."""
    out: list[str] = []
    in_fence = False
    code_lines = {ln for ln in code.split("\n") if ln.strip()}
    for line in region.split("\n"):
        if line in code_lines:
            continue
        if line.strip().startswith("```"):
            in_fence = not in_fence
            continue
        if not in_fence and not _DEF.match(line):
            out.append(line)
    text = re.sub(r"\s+", " ", "\n".join(out)).strip()
    return text[:MAX_DESCRIPTION_CHARS]


def _normalise_code(code: str) -> tuple[str, list[str]]:
    """Strip fences inside the code, decode doubly-escaped newlines, drop common indentation."""
    notes: list[str] = []
    if "```" in code:
        fenced = [body for _lang, body in _fences(code) if "def " in body or "setObjective" in body]
        if fenced:
            code = fenced[-1]
        else:
            code = "\n".join(ln for ln in code.split("\n") if not ln.strip().startswith("```"))
        notes.append("removed markdown fences inside obj_code")
    if "\n" not in code.strip() and "\\n" in code:
        code = code.replace("\\n", "\n").replace("\\t", "    ").replace('\\"', '"')
        notes.append("decoded doubly escaped newlines in obj_code")
    lines = [ln.rstrip() for ln in code.split("\n")]
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    code = "\n".join(lines)
    dedented = textwrap.dedent(code)
    if dedented != code:
        shift = len(lines[0]) - len(lines[0].lstrip()) if lines else 0
        notes.append(f"removed {shift} characters of indentation common to every line")
        code = dedented
    if code and "setObjective" in code and not _TOP_DEF.search(code):
        code = f"def {FUNCTION_NAME}(self):\n" + textwrap.indent(code, "    ")
        notes.append(f"wrapped a function body without a def line in `def {FUNCTION_NAME}(self):`")
    code, dropped = _drop_prints(code)
    if dropped:
        notes.append(f"dropped {dropped} print(...) call(s): output is not shown anywhere")
    return code + "\n" if code else code, notes


_TOP_DEF = re.compile(r"^def\s+\w+\s*\(", re.MULTILINE)


def _drop_prints(code: str) -> tuple[str, int]:
    """Remove `print(...)` statements (a block left empty gets `pass`); code that does not
    parse is returned unchanged for the checker to report."""
    try:
        tree = ast.parse(code)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return code, 0
    spans: list[tuple[int, int, bool]] = []
    for node in ast.walk(tree):
        body_lists = [getattr(node, f, None) for f in ("body", "orelse", "finalbody")]
        for body in body_lists:
            if not isinstance(body, list):
                continue
            prints = [st for st in body if _is_print(st)]
            for st in prints:
                alone = len(prints) == len(body)
                spans.append((st.lineno, st.end_lineno or st.lineno, alone and st is prints[0]))
    if not spans:
        return code, 0
    lines = code.split("\n")
    for start, end, keep_pass in sorted(spans, reverse=True):
        first = lines[start - 1]
        indent = first[: len(first) - len(first.lstrip())]
        if any(";" in ln for ln in lines[start - 1 : end]):
            return code, 0  # statements sharing a line: leave them to the interpreter
        lines[start - 1 : end] = [f"{indent}pass"] if keep_pass else []
    return "\n".join(lines), len(spans)


def _is_print(stmt: ast.stmt) -> bool:
    """A `print(...)` statement whose arguments call nothing (a call is left to the checker)."""
    if not (
        isinstance(stmt, ast.Expr)
        and isinstance(stmt.value, ast.Call)
        and isinstance(stmt.value.func, ast.Name)
        and stmt.value.func.id == "print"
    ):
        return False
    args = [*stmt.value.args, *(k.value for k in stmt.value.keywords)]
    return not any(isinstance(n, ast.Call) for a in args for n in ast.walk(a))
