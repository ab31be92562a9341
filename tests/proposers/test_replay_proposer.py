"""Recorded answers: text and JSON-lines files, in order, cycling, keyed, clear errors."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from modevolve.objective_code import parse_answer
from modevolve.proposers import (
    OfflineProposer,
    ProposalRequest,
    Proposer,
    RecordedProposer,
    ReplayError,
)

MakeRequest = Callable[..., ProposalRequest]


def test_text_files_in_order_then_exhausted(tmp_path: Path, make_request: MakeRequest) -> None:
    (tmp_path / "b.txt").write_text("second", encoding="utf-8")
    (tmp_path / "a.txt").write_text("first", encoding="utf-8")
    (tmp_path / "notes.csv").write_text("ignored", encoding="utf-8")
    prop = RecordedProposer(tmp_path)
    assert isinstance(prop, Proposer) and len(prop) == 2 and not prop.keyed
    texts = [prop.propose(make_request(step=k)).text for k in range(2)]
    assert texts == ["first", "second"]
    with pytest.raises(ReplayError, match="exhausted: all 2"):
        prop.propose(make_request(step=2))


def test_cycling(tmp_path: Path, make_request: MakeRequest) -> None:
    f = tmp_path / "answers.jsonl"
    f.write_text('{"text": "x"}\n\n{"answer": "y"}\n', encoding="utf-8")
    prop = RecordedProposer(f, cycle=True)
    got = [prop.propose(make_request()).text for _ in range(5)]
    assert got == ["x", "y", "x", "y", "x"]


def test_keyed_jsonl_and_answer_objects(tmp_path: Path, make_request: MakeRequest) -> None:
    offline = OfflineProposer(0)
    lines = []
    for ind in range(2):
        for step in range(2):
            text = offline.propose(make_request(individual=ind, step=step)).text
            lines.append(json.dumps({"individual": ind, "step": step, "text": text}))
    f = tmp_path / "run.jsonl"
    f.write_text("\n".join(lines) + "\n", encoding="utf-8")
    prop = RecordedProposer([f], label="paper run")
    assert prop.keyed
    for ind, step in ((1, 0), (0, 1), (1, 1)):
        answer = prop.propose(make_request(individual=ind, step=step))
        assert answer.text == offline.propose(make_request(individual=ind, step=step)).text
        assert answer.proposer == "paper run" and answer.cached
        parse_answer(answer.text)
    with pytest.raises(ReplayError, match="individual 5, step 0, sample 0"):
        prop.propose(make_request(individual=5))
    # a line that is itself an answer object is played back as is
    obj = tmp_path / "obj.jsonl"
    line = json.dumps({"obj_description": "d", "obj_code": "def dynamic_obj_func(self): pass"})
    obj.write_text(line + "\n", encoding="utf-8")
    assert RecordedProposer(obj).propose(make_request()).text == line


def test_keys_from_file_names(tmp_path: Path, make_request: MakeRequest) -> None:
    (tmp_path / "ind0_step1.txt").write_text("a", encoding="utf-8")
    (tmp_path / "individual-2_step-0_sample-1.json").write_text("b", encoding="utf-8")
    prop = RecordedProposer(tmp_path)
    assert prop.keyed
    assert prop.propose(make_request(individual=0, step=1)).text == "a"
    assert prop.propose(make_request(individual=2, step=0, sample=1)).text == "b"


def test_errors(tmp_path: Path) -> None:
    with pytest.raises(ReplayError, match="no such file"):
        RecordedProposer(tmp_path / "missing")
    with pytest.raises(ReplayError, match="no answer files"):
        RecordedProposer(tmp_path)
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"text": "ok"}\nnot json\n', encoding="utf-8")
    with pytest.raises(ReplayError, match=r"bad.jsonl:2: not a JSON line"):
        RecordedProposer(bad)
    bad.write_text('{"step": 1}\n', encoding="utf-8")
    with pytest.raises(ReplayError, match="no `text`"):
        RecordedProposer(bad)
    dup = tmp_path / "dup.jsonl"
    dup.write_text('{"individual": 0, "step": 0, "text": "a"}\n' * 2, encoding="utf-8")
    with pytest.raises(ReplayError, match="also in"):
        RecordedProposer(dup)


def _individual(ind: int, answers: dict[int, str]) -> dict:
    """An evolution's individual file: steps 0..3, queried where `answers` has the step."""
    steps = [{"step": k, "queried": k in answers, "answer": answers.get(k, "")} for k in range(4)]
    return {"id": ind, "generation": 0, "fitness": 1.0, "steps": steps}


def test_run_dir_plays_back_exactly_its_individuals_answers(
    tmp_path: Path, make_request: MakeRequest
) -> None:
    run = tmp_path / "run"
    (run / "individuals").mkdir(parents=True)
    (run / "config.json").write_text('{"settings": {}, "scenario": {}}', encoding="utf-8")
    (run / "summary.json").write_text('{"best_fitness": 1.0}', encoding="utf-8")
    (run / "best").mkdir()
    (run / "best" / "objective.txt").write_text("not an answer of this run", encoding="utf-8")
    for ind, answers in ((0, {0: "a0", 2: "a2"}), (1, {0: "b0"})):
        doc = json.dumps(_individual(ind, answers))
        (run / "individuals" / f"ind_{ind:05d}.json").write_text(doc, encoding="utf-8")
    prop = RecordedProposer(run)
    assert prop.keyed and sorted(r.text for r in prop.records) == ["a0", "a2", "b0"]
    # an evolution's request carries sample = individual: a key without a sample serves it
    assert prop.propose(make_request(individual=1, step=0, sample=1)).text == "b0"
    assert prop.propose(make_request(individual=0, step=2, sample=0)).text == "a2"
    with pytest.raises(ReplayError, match=r"individual 1, step 2.*0/0/\*"):
        prop.propose(make_request(individual=1, step=2, sample=1))
    # one individual file, or the individuals folder, is the same source
    assert len(RecordedProposer(run / "individuals" / "ind_00000.json")) == 2
    assert len(RecordedProposer(run / "individuals")) == 3


def test_what_holds_no_answers_is_refused(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text('{"settings": {}}', encoding="utf-8")
    with pytest.raises(ReplayError, match="run directory with no recorded answers"):
        RecordedProposer(run)
    (run / "llm_cache").mkdir()
    with pytest.raises(ReplayError, match="--proposer llm --replay-only"):
        RecordedProposer(run)
    with pytest.raises(ReplayError, match=r"config\.json: not a recorded answer"):
        RecordedProposer(run / "config.json")
    folder = tmp_path / "answers"
    folder.mkdir()
    (folder / "a.txt").write_text("an answer", encoding="utf-8")
    (folder / "summary.json").write_text('{"best_fitness": 3}', encoding="utf-8")
    with pytest.raises(ReplayError, match=r"summary\.json: not a recorded answer"):
        RecordedProposer(folder)
    (folder / "summary.json").unlink()
    (folder / "raw.json").write_text("```json\n{broken", encoding="utf-8")  # a raw LLM answer
    assert [r.text[:3] for r in RecordedProposer(folder).records] == ["an ", "```"]
    (folder / "b.md").write_bytes(b"\xff\xfe")
    with pytest.raises(ReplayError, match="not UTF-8"):
        RecordedProposer(folder)
