"""Formatting a block of setpoint values once, however often the same block comes again.

Most of an export's time is float-to-text conversion (about 200 ns a value, 16 values a row).
A program's REPEATs, loops and procedure calls replay the same motions, so the blocks of joint
values repeat exactly: a one-hour program of 150 passes has a few distinct blocks, each written
150 times. `RowTexts` keeps the text of each distinct block (keyed by its values' bytes, so only
identical values share a text) and gives it back per row; the writers put the columns that do
change (time, instruction) around it. Bounded: past `budget` characters it stops keeping new
blocks and just formats them, so memory stays that of the stream, not of the file.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

# characters of kept text at most (a one-hour program's distinct blocks need about 3 million)
TEXT_BUDGET = 32_000_000


class RowTexts:
    """Per-row texts of blocks of values, each distinct block formatted once."""

    def __init__(self, render: Callable[[tuple[np.ndarray, ...]], list[str]],
                 budget: int | None = None):
        self._render = render  # the block's arrays -> one text per row
        self._kept: dict[tuple[bytes, ...], list[str]] = {}
        self._budget = TEXT_BUDGET if budget is None else budget

    def rows(self, *arrays: np.ndarray) -> list[str]:
        """The rows' texts of `arrays` (each (n, ...)): from the cache or rendered now."""
        key = tuple(np.ascontiguousarray(a).tobytes() for a in arrays) + (str(arrays[0].shape).encode(),)
        texts = self._kept.get(key)
        if texts is None:
            texts = self._render(arrays)
            size = sum(len(k) for k in key) + sum(map(len, texts))
            if size <= self._budget:
                self._kept[key] = texts
                self._budget -= size
        return texts
