"""Storage of a compiled MILP's rows: growable arrays and CSR row blocks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


class Grow:
    """Append-only numpy array with amortised O(1) appends."""

    __slots__ = ("_buf", "n")

    def __init__(self, dtype: Any, capacity: int = 64) -> None:
        self._buf = np.empty(capacity, dtype=dtype)
        self.n = 0

    def _reserve(self, extra: int) -> None:
        need = self.n + extra
        if need > len(self._buf):
            buf = np.empty(max(need, 2 * len(self._buf)), dtype=self._buf.dtype)
            buf[: self.n] = self._buf[: self.n]
            self._buf = buf

    def append(self, value: Any) -> None:
        if self.n == len(self._buf):
            self._reserve(1)
        self._buf[self.n] = value
        self.n += 1

    def extend(self, values: Any, count: int) -> None:
        self._reserve(count)
        self._buf[self.n : self.n + count] = values
        self.n += count

    def view(self) -> np.ndarray:
        return self._buf[: self.n]

    def item(self, i: int) -> Any:
        return self._buf[i].item()


@dataclass(frozen=True)
class CsrRows:
    """Rows lower <= A x <= upper with A in CSR form (absolute column indices)."""

    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def n(self) -> int:
        return len(self.lower)

    @staticmethod
    def concat(blocks: list[CsrRows]) -> CsrRows:
        blocks = [b for b in blocks if b.n]
        if not blocks:
            z = np.zeros(0)
            return CsrRows(np.zeros(1, np.int64), np.zeros(0, np.int64), z, z, z)
        if len(blocks) == 1:
            return blocks[0]
        ptrs, off = [np.zeros(1, np.int64)], 0
        for b in blocks:
            ptrs.append(b.indptr[1:] + off)
            off += int(b.indptr[-1])
        return CsrRows(
            np.concatenate(ptrs),
            np.concatenate([b.indices for b in blocks]),
            np.concatenate([b.data for b in blocks]),
            np.concatenate([b.lower for b in blocks]),
            np.concatenate([b.upper for b in blocks]),
        )


class RowStore:
    """Rows added one at a time (Python lists) or in numpy blocks, kept in insertion order."""

    __slots__ = ("_blocks", "_hi", "_idx", "_lo", "_ptr", "_val", "n")

    def __init__(self) -> None:
        self._blocks: list[CsrRows] = []
        self._ptr: list[int] = [0]
        self._idx: list[int] = []
        self._val: list[float] = []
        self._lo: list[float] = []
        self._hi: list[float] = []
        self.n = 0

    def add(self, row: dict[int, float], lo: float, hi: float) -> None:
        self._idx.extend(row.keys())
        self._val.extend(row.values())
        self._ptr.append(len(self._idx))
        self._lo.append(lo)
        self._hi.append(hi)
        self.n += 1

    def add_block(self, block: CsrRows) -> None:
        self._flush()
        self._blocks.append(block)
        self.n += block.n

    def _flush(self) -> None:
        if self._lo:
            self._blocks.append(
                CsrRows(
                    np.asarray(self._ptr, dtype=np.int64),
                    np.asarray(self._idx, dtype=np.int64),
                    np.asarray(self._val, dtype=np.float64),
                    np.asarray(self._lo, dtype=np.float64),
                    np.asarray(self._hi, dtype=np.float64),
                )
            )
            self._ptr, self._idx, self._val, self._lo, self._hi = [0], [], [], [], []

    def csr(self) -> CsrRows:
        self._flush()
        merged = CsrRows.concat(self._blocks)
        self._blocks = [merged] if merged.n else []
        return merged


def csr_from_coo(
    rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, n_rows: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(indptr, indices, data) of the entries grouped by row (order within a row kept)."""
    order = np.argsort(rows, kind="stable")
    indptr = np.zeros(n_rows + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n_rows), out=indptr[1:])
    return indptr, cols[order].astype(np.int64), vals[order].astype(np.float64)
