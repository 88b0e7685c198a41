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


def add_cpu_time(owner: object, attr: str, label: str, spent: dict[str, float]) -> None:
    """Replace `owner.attr` (a function of a module or class) by one that adds the CPU time of
    each call to spent[label]: where a phase's time goes, inclusive of what it calls."""
    import functools

    original = getattr(owner, attr)

    def timed(*args, **kwargs):
        start = time.process_time()
        try:
            return original(*args, **kwargs)
        finally:
            spent[label] = spent.get(label, 0.0) + time.process_time() - start
    setattr(owner, attr, functools.wraps(original)(timed))
