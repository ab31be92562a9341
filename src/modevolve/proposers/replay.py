"""Recorded answers played back as a proposer (tests, re-running published runs).

Sources are files or folders (a folder's `*.txt`, `*.json`, `*.jsonl`, `*.md` files, by name):
- `.txt`, `.md`, `.json`: the whole file is one answer. A name such as `ind2_step3.txt` or
  `individual-2_step-3_sample-1.json` keys it by (individual, step[, sample]).
- `.jsonl`: one answer per line: a record `{"text": ..., "individual": i, "step": k,
  "sample": s}` (keys optional; `answer` or `raw_text` for `text`), or an answer object itself
  (`{"obj_description": ..., "obj_code": ...}`, played back as the line's text).
When every answer is keyed, requests are served by (individual, step, sample); otherwise answers
are served in order (cycling when `cycle=True`).
"""

from __future__ import annotations

import json
import re
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from modevolve.errors import ModevolveError
from modevolve.proposers.base import Concurrency, Proposal, ProposalRequest
from modevolve.userfiles import read_text

SUFFIXES = (".txt", ".md", ".json", ".jsonl")
_KEY_IN_NAME = re.compile(
    r"ind(?:ividual)?[-_]?(\d+)[-_.]*step[-_]?(\d+)(?:[-_.]*sample[-_]?(\d+))?", re.IGNORECASE
)


class ReplayError(ModevolveError, LookupError):
    """No recorded answer for a request (exhausted, or no answer under that key)."""


@dataclass(frozen=True, slots=True)
class Recorded:
    """One recorded answer and where it came from; `key` is (individual, step, sample) or None."""

    text: str
    origin: str
    key: tuple[int, int, int] | None = None


def load_recorded(sources: str | Path | Iterable[str | Path]) -> tuple[Recorded, ...]:
    """Read every recorded answer of `sources` (files or folders), in order."""
    if isinstance(sources, str | Path):
        sources = [sources]
    files: list[Path] = []
    for src in sources:
        path = Path(src)
        if path.is_dir() and (path / "config.json").is_file() and (path / "individuals").is_dir():
            raise ReplayError(
                f"{path}: an evolution's run directory, not a folder of recorded answers (its "
                "config.json and summary.json are no answers); give answer files or their folder"
            )
        if path.is_dir():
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


def _read_file(file: Path) -> list[Recorded]:
    text = read_text(file)
    if file.suffix != ".jsonl":
        m = _KEY_IN_NAME.search(file.stem)
        key = None if m is None else (int(m.group(1)), int(m.group(2)), int(m.group(3) or 0))
        return [Recorded(text, str(file), key)]
    records: list[Recorded] = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        where = f"{file}:{n}"
        try:
            doc = json.loads(line)
        except json.JSONDecodeError as e:
            raise ReplayError(f"{where}: not a JSON line ({e.msg})") from None
        if not isinstance(doc, dict):
            raise ReplayError(f"{where}: expected a JSON object")
        if "obj_code" in doc:
            records.append(Recorded(line, where))
            continue
        answer = next((doc[k] for k in ("text", "answer", "raw_text") if k in doc), None)
        if not isinstance(answer, str):
            raise ReplayError(f"{where}: no `text` (or `answer`, `raw_text`) string field")
        key = None
        if "individual" in doc and "step" in doc:
            try:
                key = (int(doc["individual"]), int(doc["step"]), int(doc.get("sample", 0)))
            except (TypeError, ValueError):
                raise ReplayError(f"{where}: individual, step, sample must be integers") from None
        records.append(Recorded(answer, where, key))
    return records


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
        self._by_key: dict[tuple[int, int, int], Recorded] = {}
        if self.keyed:
            for r in self.records:
                assert r.key is not None
                if r.key in self._by_key:
                    raise ReplayError(
                        f"{r.origin}: answer for individual {r.key[0]}, step {r.key[1]}, "
                        f"sample {r.key[2]} is also in {self._by_key[r.key].origin}"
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
            if key not in self._by_key:
                have = ", ".join(f"{i}/{k}/{s}" for i, k, s in sorted(self._by_key)[:20])
                raise ReplayError(
                    f"no recorded answer for individual {key[0]}, step {key[1]}, sample "
                    f"{key[2]} (recorded individual/step/sample: {have})"
                )
            return self._by_key[key]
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
