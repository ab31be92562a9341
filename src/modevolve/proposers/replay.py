"""Recorded answers played back as a proposer (tests, re-running published runs).

Sources are files or folders (a folder's `*.txt`, `*.json`, `*.jsonl`, `*.md` files, by name):
- `.txt`, `.md`: the whole file is one answer. A name such as `ind2_step3.txt` or
  `individual-2_step-3_sample-1.md` keys it by (individual, step[, sample]).
- `.json`: an answer object (`{"obj_description": ..., "obj_code": ...}`, the whole file is the
  answer, keyed by its name as above), a record as in `.jsonl`, or an evolution's individual
  (`individuals/ind_00002.json`: the answer of each step it queried, keyed by (individual,
  step)); a file that is not JSON is one raw answer; any other JSON is refused (it is no answer).
- `.jsonl`: one answer per line: a record `{"text": ..., "individual": i, "step": k,
  "sample": s}` (keys optional; `answer` or `raw_text` for `text`), or an answer object itself
  (`{"obj_description": ..., "obj_code": ...}`, played back as the line's text).
- an evolution's run directory: exactly the answers its individuals recorded (`individuals/`;
  its other files are no answers). Its `llm_cache/` replays with `--proposer llm --replay-only`.
When every answer is keyed, requests are served by (individual, step, sample) (a key without a
sample serves every sample); otherwise answers are served in order (cycling when `cycle=True`).
"""

from __future__ import annotations

import json
import re
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modevolve.errors import RunStopped
from modevolve.proposers.base import Concurrency, Proposal, ProposalRequest
from modevolve.runlayout import RunLayout
from modevolve.userfiles import read_text

SUFFIXES = (".txt", ".md", ".json", ".jsonl")
_KEY_IN_NAME = re.compile(
    r"ind(?:ividual)?[-_]?(\d+)[-_.]*step[-_]?(\d+)(?:[-_.]*sample[-_]?(\d+))?", re.IGNORECASE
)


#: (individual, step, sample); a sample of None serves every sample.
Key = tuple[int, int, int | None]


class ReplayError(RunStopped, LookupError):
    """No recorded answer for a request (exhausted, or no answer under that key)."""

    kind = "replay"


@dataclass(frozen=True, slots=True)
class Recorded:
    """One recorded answer and where it came from; `key` is (individual, step, sample) or None."""

    text: str
    origin: str
    key: Key | None = None


def load_recorded(sources: str | Path | Iterable[str | Path]) -> tuple[Recorded, ...]:
    """Read every recorded answer of `sources` (files or folders), in order."""
    if isinstance(sources, str | Path):
        sources = [sources]
    files: list[Path] = []
    for src in sources:
        path = Path(src)
        if is_run_dir(path):
            files.extend(_run_answer_files(path))
        elif path.is_dir():
            found = sorted(p for p in path.iterdir() if p.is_file() and p.suffix in SUFFIXES)
            if not found:
                raise ReplayError(f"{path}: no answer files ({', '.join(SUFFIXES)}) in folder")
            files.extend(found)
        elif path.is_file():
            files.append(path)
        else:
            raise ReplayError(f"{path}: no such file or folder of recorded answers")
    out: list[Recorded] = []
    for file in files:
        out.extend(_read_file(file))
    if not out:
        raise ReplayError(f"no recorded answers in {', '.join(map(str, files))}")
    return tuple(out)


def is_run_dir(path: Path) -> bool:
    """An evolution's run directory (`runlayout`): its config or its individuals."""
    return RunLayout(path).looks_like_run()


def _run_answer_files(run_dir: Path) -> list[Path]:
    """The individual files of a run directory; none is one line saying so."""
    found = RunLayout(run_dir).individual_files()
    if not found:
        cache = " (its llm_cache replays with --proposer llm --replay-only)"
        has_cache = RunLayout(run_dir).llm_cache_dir.is_dir()
        raise ReplayError(
            f"{run_dir}: an evolution's run directory with no recorded answers (no "
            f"individuals/ind_*.json){cache if has_cache else ''}"
        )
    return found


def _read_file(file: Path) -> list[Recorded]:
    text = read_text(file)
    if file.suffix == ".jsonl":
        return [r for n, line in enumerate(text.splitlines(), 1) for r in _line(file, n, line)]
    m = _KEY_IN_NAME.search(file.stem)
    key = None if m is None else (int(m.group(1)), int(m.group(2)), _sample(m.group(3)))
    if file.suffix != ".json":
        return [Recorded(text, str(file), key)]
    try:
        doc = json.loads(text)
    except ValueError:
        return [Recorded(text, str(file), key)]  # a raw answer saved as .json
    if isinstance(doc, dict) and "obj_code" in doc:
        return [Recorded(text, str(file), key)]
    if isinstance(doc, dict) and isinstance(doc.get("steps"), list) and "id" in doc:
        return _individual(file, doc)
    if isinstance(doc, dict) and any(k in doc for k in _TEXT_KEYS):
        return _record(str(file), doc)
    raise ReplayError(
        f"{file}: not a recorded answer (a JSON answer has an obj_code key, a record a text "
        "key, an individual its steps)"
    )


_TEXT_KEYS = ("text", "answer", "raw_text")


def _sample(group: str | None) -> int | None:
    return None if group is None else int(group)


def _line(file: Path, n: int, line: str) -> list[Recorded]:
    if not line.strip():
        return []
    where = f"{file}:{n}"
    try:
        doc = json.loads(line)
    except json.JSONDecodeError as e:
        raise ReplayError(f"{where}: not a JSON line ({e.msg})") from None
    if not isinstance(doc, dict):
        raise ReplayError(f"{where}: expected a JSON object")
    if "obj_code" in doc:
        return [Recorded(line, where)]
    return _record(where, doc)


def _record(where: str, doc: dict[str, Any]) -> list[Recorded]:
    """A record `{"text": ..., "individual": i, "step": k, "sample": s}` (keys optional)."""
    answer = next((doc[k] for k in _TEXT_KEYS if k in doc), None)
    if not isinstance(answer, str):
        raise ReplayError(f"{where}: no `text` (or `answer`, `raw_text`) string field")
    key = None
    if "individual" in doc and "step" in doc:
        sample = doc.get("sample")
        try:
            key = (
                int(doc["individual"]),
                int(doc["step"]),
                None if sample is None else int(sample),
            )
        except (TypeError, ValueError):
            raise ReplayError(f"{where}: individual, step, sample must be integers") from None
    return [Recorded(answer, where, key)]


def _individual(file: Path, doc: dict[str, Any]) -> list[Recorded]:
    """The answers an evolution's individual recorded: each queried step's, by (id, step)."""
    steps = doc["steps"]
    assert isinstance(steps, list)
    out = []
    try:
        ind = int(doc["id"])
        for s in steps:
            if isinstance(s, dict) and s.get("queried"):
                answer = s.get("answer", "")
                if not isinstance(answer, str):
                    raise TypeError(answer)
                out.append(
                    Recorded(answer, f"{file} step {s['step']}", (ind, int(s["step"]), None))
                )
    except (TypeError, KeyError, ValueError):
        raise ReplayError(
            f"{file}: not an individual's record (its id or steps are broken)"
        ) from None
    return out


class RecordedProposer:
    """Plays back recorded answers: keyed by (individual, step, sample) when all are keyed,
    else in order; raises `ReplayError` when exhausted (unless `cycle`) or a key is missing."""

    name = "replay"
    concurrency: Concurrency = "thread"  # reading files: no CPU to spread

    def __init__(
        self,
        sources: str | Path | Iterable[str | Path],
        *,
        cycle: bool = False,
        label: str = "recorded answers",
    ) -> None:
        self.records = load_recorded(sources)
        self.cycle = cycle
        self.label = label
        self.keyed = all(r.key is not None for r in self.records)
        self._by_key: dict[Key, Recorded] = {}
        if self.keyed:
            for r in self.records:
                assert r.key is not None
                if r.key in self._by_key:
                    raise ReplayError(
                        f"{r.origin}: answer for individual {r.key[0]}, step {r.key[1]}, "
                        f"sample {_show(r.key[2])} is also in {self._by_key[r.key].origin}"
                    )
                self._by_key[r.key] = r
        self._next = 0
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        mode = "keyed" if self.keyed else ("cycling" if self.cycle else "in order")
        return f"RecordedProposer({len(self.records)} answers, {mode})"

    def __len__(self) -> int:
        return len(self.records)

    def propose(self, req: ProposalRequest) -> Proposal:
        record = self._lookup(req)
        return Proposal(text=record.text, proposer=self.label, cached=True, notes=(record.origin,))

    def _lookup(self, req: ProposalRequest) -> Recorded:
        if self.keyed:
            key = (req.individual, req.step, req.sample)
            found = self._by_key.get(key) or self._by_key.get((req.individual, req.step, None))
            if found is None:
                keys = sorted(
                    self._by_key, key=lambda k: (k[0], k[1], -1 if k[2] is None else k[2])
                )
                have = ", ".join(f"{i}/{k}/{_show(s)}" for i, k, s in keys[:20])
                raise ReplayError(
                    f"no recorded answer for individual {key[0]}, step {key[1]}, sample "
                    f"{key[2]} (recorded individual/step/sample: {have})"
                )
            return found
        with self._lock:
            i = self._next
            if i >= len(self.records):
                if not self.cycle:
                    raise ReplayError(
                        f"recorded answers exhausted: all {len(self.records)} were played back "
                        f"(request: individual {req.individual}, step {req.step}); pass "
                        "cycle=True to start again"
                    )
                i %= len(self.records)
            self._next = i + 1
        return self.records[i]


def _show(sample: int | None) -> str:
    return "*" if sample is None else str(sample)
