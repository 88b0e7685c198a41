"""The one timing helper every benchmark uses: best of several repeats on a noisy machine."""

from __future__ import annotations

import time


def best_of(repeats: int, fn) -> float:
    """Shortest wall time (s) of `repeats` calls of fn: the least disturbed by other load."""
    best = float("inf")
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best
