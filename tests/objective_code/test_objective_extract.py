"""Extraction of objective code from raw answers, and extraction/compile rates per format."""

from __future__ import annotations

import json
import textwrap
from collections.abc import Callable

import pytest
from objective_direct import ANSWERS, answer_text

from modevolve.objective_code import (
    ErrorTally,
    ObjectiveCodeError,
    Verdict,
    check_answer,
    extract_answer,
    parse_answer,
)

CODE = (
    "def dynamic_obj_func(self):\n"
    "    cost1 = gb.quicksum(self.y[v, p] * self.M for v in self.taxi for p in self.passenger)\n"
    "    weights = [1]\n"
    "    costs = [cost1]\n"
    "    self.model.setObjective(sum(w * c for w, c in zip(weights, costs)), gb.GRB.MINIMIZE)\n"
)
DESC = "A tiny objective."
JSON = json.dumps({"obj_description": DESC, "obj_code": CODE})


def test_plain_json() -> None:
    ex = extract_answer(JSON)
    assert (ex.code, ex.description, ex.format) == (CODE, DESC, "json")


def test_json_in_fence_and_prose() -> None:
    ex = extract_answer(f"Sure, here it is:\n```json\n{JSON}\n```\nHope it helps.")
    assert (ex.code, ex.format) == (CODE, "json_fenced")
    ex = extract_answer(f"The answer is {JSON} as requested.")
    assert (ex.code, ex.description, ex.format) == (CODE, DESC, "json_in_prose")


def test_think_blocks_closed_unclosed_and_orphan_close() -> None:
    decoy = json.dumps({"obj_description": "draft", "obj_code": "def f(self): pass"})
    ex = extract_answer(f"<think>first idea {decoy}</think>\n{JSON}")
    assert ex.code == CODE and "dropped a <think> block" in ex.notes
    ex = extract_answer(f"reasoning with {decoy} ...</think>\n\n{JSON}")
    assert ex.code == CODE
    ex = extract_answer(f"<think>long reasoning... final draft:\n{JSON}\nI think this is")
    assert ex.code == CODE
    assert "objective found inside the reasoning block, not after it" in ex.notes


def test_bad_escapes_and_raw_newlines_in_json_strings() -> None:
    raw = '{"obj_description": "uses arrival\\_time \\(busy\\)", "obj_code": "' + CODE + '"}'
    ex = extract_answer(raw)
    assert ex.code == CODE and ex.format == "json_repaired"
    assert ex.description == "uses arrival\\_time \\(busy\\)"


def test_unescaped_quotes_fall_back_to_lenient_scan() -> None:
    code = CODE.replace("weights = [1]", 'tag = "x"\n    weights = [1]')
    raw = '{"obj_description": "d", "obj_code": "' + code + '"}'
    ex = extract_answer(raw)
    assert ex.code == code and ex.format == "json_repaired"


def test_python_dict_and_triple_quotes() -> None:
    raw = "{'obj_description': 'd', 'obj_code': '''" + CODE + "'''}"
    ex = extract_answer(raw)
    assert (ex.code, ex.format) == (CODE, "python_dict")


def test_doubly_escaped_newlines() -> None:
    raw = json.dumps({"obj_description": "d", "obj_code": CODE.replace("\n", "\\n")})
    ex = extract_answer(raw)
    assert ex.code == CODE
    assert "decoded doubly escaped newlines in obj_code" in ex.notes


def test_bare_def_in_prose_and_in_fence() -> None:
    ex = extract_answer(f"My objective:\n\n{CODE}\nIt uses M.")
    assert (ex.code, ex.format) == (CODE, "def_in_prose")
    assert ex.description == "My objective: It uses M."
    ex = extract_answer(f"```python\nimport gurobipy as gb\n\n{CODE}```")
    assert ex.format == "def_fenced" and ex.code.startswith("import gurobipy as gb\n")


def test_common_extra_indentation_is_removed() -> None:
    indented = textwrap.indent(CODE, "        ")
    ex = extract_answer(json.dumps({"obj_code": indented}))
    assert ex.code == CODE
    assert any("indentation" in n for n in ex.notes)


def test_fences_inside_obj_code_are_removed() -> None:
    ex = extract_answer(json.dumps({"obj_code": f"```python\n{CODE}```"}))
    assert ex.code == CODE


@pytest.mark.parametrize(
    "text",
    ["", "   ", "I cannot help with that.", '{"obj_description": "no code"}', "<think>hmm"],
)
def test_no_objective_is_an_extraction_error(text: str) -> None:
    with pytest.raises(ObjectiveCodeError) as info:
        extract_answer(text)
    assert info.value.verdict.error_kind == "extraction"
    assert "obj_code" in info.value.verdict.message_llm


def test_huge_answer_is_refused_before_scanning() -> None:
    with pytest.raises(ObjectiveCodeError) as info:
        extract_answer("x" * 500_000)
    assert info.value.verdict.error_kind == "too_large"


# ---------------------------------------------------------------------------- rates per format

FORMATS: dict[str, Callable[[str, str], str]] = {
    "json": lambda code, desc: json.dumps({"obj_description": desc, "obj_code": code}),
    "json_pretty_fenced": lambda code, desc: (
        "Here is my answer:\n```json\n"
        + json.dumps({"obj_description": desc, "obj_code": code}, indent=2)
        + "\n```\n"
    ),
    "think_then_json_in_prose": lambda code, desc: (
        "<think>\nLet me reason about the costs.\n</think>\nProposal: "
        + json.dumps({"obj_description": desc, "obj_code": code})
        + " Done."
    ),
    "orphan_close_think": lambda code, desc: (
        "Reasoning about weights...\n</think>\n"
        + json.dumps({"obj_description": desc, "obj_code": code})
    ),
    "unclosed_think": lambda code, desc: (
        "<think>\nDraft:\n" + json.dumps({"obj_description": desc, "obj_code": code})
    ),
    "raw_newlines_bad_escapes": lambda code, desc: (
        '{"obj_description": "' + desc + ' \\(v\\_p\\)", "obj_code": "' + code + '"}'
    ),
    "python_dict_triple_quotes": lambda code, desc: (
        "{'obj_description': '" + desc + "', 'obj_code': '''" + code + "'''}"
    ),
    "double_escaped": lambda code, desc: json.dumps(
        {"obj_description": desc, "obj_code": code.replace("\n", "\\n")}
    ),
    "indented_extra_8": lambda code, desc: json.dumps(
        {"obj_description": desc, "obj_code": textwrap.indent(code, "        ")}
    ),
    "def_fenced_with_import": lambda code, desc: (
        f"{desc}\n```python\nimport gurobipy as gb\nimport math\n\n{code}\n```"
    ),
    "def_in_prose": lambda code, desc: f"{desc}\n\n{code}\n\nThat is all.",
    "tabs": lambda code, desc: "```python\n" + code.replace("    ", "\t") + "```",
}


def _canonical_codes() -> dict[str, str]:
    out = {}
    for name in sorted(ANSWERS):
        program = parse_answer(answer_text(name))
        out.setdefault(ANSWERS[name].__name__, program.code)
    return out


def rates_table() -> dict[str, tuple[float, float, int]]:
    """format -> (extraction rate, compile rate, answers) over the five paper objectives."""
    codes = _canonical_codes()
    table: dict[str, tuple[float, float, int]] = {}
    for fmt, make in FORMATS.items():
        extracted = 0
        tally = ErrorTally()
        for code in codes.values():
            text = make(code.rstrip("\n"), "Objective description.")
            try:
                extract_answer(text)
                extracted += 1
            except ObjectiveCodeError:
                pass
            tally.add(check_answer(text))
        n = len(codes)
        table[fmt] = (extracted / n, 1 - tally.rate(), n)
    files = ErrorTally()
    files.extend(check_answer(answer_text(name)) for name in ANSWERS)
    table["corpus files (tests/data/objectives)"] = (1.0, 1 - files.rate(), files.total)
    return table


def test_every_format_extracts_and_compiles(capsys: pytest.CaptureFixture[str]) -> None:
    table = rates_table()
    with capsys.disabled():
        print("\nformat                                   extract  compile  n")
        for fmt, (ext, comp, n) in table.items():
            print(f"{fmt:40s} {ext:7.0%} {comp:8.0%} {n:2d}")
    assert all(ext == 1.0 and comp == 1.0 for ext, comp, _ in table.values()), table


def test_error_tally_counts_kinds() -> None:
    tally = ErrorTally()
    tally.add(Verdict.success())
    tally.add(Verdict.failure("syntax", "bad"))
    tally.add(Verdict.failure("nonlinear", "if on y"))
    tally.add(Verdict.failure("syntax", "bad"))
    assert tally.total == 4 and tally.invalid == 3
    assert tally.rate() == 0.75 and tally.rate("syntax") == 0.5
    row = tally.as_row()
    assert row["syntax"] == 2 and row["nonlinear"] == 1 and row["error_rate"] == 0.75
    with pytest.raises(ValueError):
        Verdict(ok=False)


def test_body_only_answer_starting_with_print_is_wrapped() -> None:
    """The paper's examples start with `print("Creating dynamic objectives ...")`; a body
    without its def line (uniformly indented, in the JSON) is wrapped and the prints dropped."""
    import json

    from modevolve.objective_code import check_answer

    body = (
        '    print("Creating dynamic objectives ...")\n'
        "    cost1 = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)\n"
        "    for v in self.taxi:\n"
        "        print(v)\n"
        '    print(f"cost1 {cost1}")\n'
        "    self.model.setObjective(cost1, gb.GRB.MINIMIZE)\n"
    )
    for text in (json.dumps({"obj_description": "d", "obj_code": body}), body):
        verdict = check_answer(text)
        assert verdict.ok, verdict.message
        notes = " ".join(verdict.notes)
        assert "wrapped a function body" in notes
        assert "dropped 3 print(...) call(s)" in notes


def test_print_with_a_call_inside_is_left_to_the_checker() -> None:
    from modevolve.objective_code import check_answer

    code = (
        "def dynamic_obj_func(self):\n    print(open('x', 'w'))\n"
        "    self.model.setObjective(0, gb.GRB.MINIMIZE)\n"
    )
    verdict = check_answer(code)
    assert not verdict.ok and verdict.error_kind == "forbidden"
