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


CALIBRATION_LOOP = 30_000_000  # additions of `sum(range(...))`: a fixed piece of pure Python


def machine_speed(repeats: int = 3) -> float:
    """CPU seconds of a fixed pure-Python loop, best of `repeats`: how fast this (shared,
    virtual) machine is right now. Absolute figures taken minutes apart scale with it (on the
    development VM it has read from 0.37 s to 0.8 s within one afternoon); ratios of figures
    taken together do not."""
    best = float("inf")
    for _ in range(max(1, repeats)):
        start = time.process_time()
        sum(range(CALIBRATION_LOOP))
        best = min(best, time.process_time() - start)
    return best
