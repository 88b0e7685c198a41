"""Suggestions for "did you mean": the closest known words to a misspelt one, by an edit
distance that counts a swap of two neighbouring letters as one edit (`MOVJE` is one edit from `MOVEJ`).

Every candidate at the smallest distance is returned, so a tie is shown as a tie and the
suggestion never picks one of two equally close commands (a joint move for a straight line).
"""

from __future__ import annotations

from typing import Iterable


def distance(a: str, b: str, limit: int | None = None) -> int:
    """Optimal-string-alignment distance: insertions, deletions, substitutions and swaps of
    adjacent characters each cost 1 (the restricted Damerau-Levenshtein distance).

    With `limit`, stops as soon as the distance must exceed it (returning limit + 1): no
    later row can be cheaper than the two rows before it, so a word far from `a` costs a row
    or two, not the whole table. Any result above `limit` only means "farther than that".
    """
    rows = len(a) + 1
    cols = len(b) + 1
    previous2: list[int] = []
    previous = list(range(cols))
    for i in range(1, rows):
        current = [i] + [0] * (cols - 1)
        for j in range(1, cols):
            cost = 0 if a[i - 1] == b[j - 1] else 1
            best = min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                best = min(best, previous2[j - 2] + 1)
            current[j] = best
        if limit is not None and min(current) > limit and min(previous) > limit:
            return limit + 1
        previous2, previous = previous, current
    return previous[-1]


def closest(word: str, candidates: Iterable[str], *, ignore_case: bool = True) -> list[str]:
    """The candidates nearest to `word`, in their given order; [] when none is near enough.

    Near enough: at most a third of the longer word's letters differ (at least one edit), the
    threshold difflib's 0.6 ratio roughly gave, so `x` does not "mean" `MOVEJ`.
    """
    key = word.lower() if ignore_case else word
    best: list[str] = []
    best_distance = None
    for candidate in dict.fromkeys(candidates):
        other = candidate.lower() if ignore_case else candidate
        limit = max(1, max(len(key), len(other)) // 3)
        if abs(len(key) - len(other)) > limit:
            continue
        d = distance(key, other, limit)
        if d > limit or d == 0 and candidate == word:
            continue
        if best_distance is None or d < best_distance:
            best, best_distance = [candidate], d
        elif d == best_distance:
            best.append(candidate)
    return best


def did_you_mean(options: list[str]) -> str | None:
    """The help line for the result of `closest` (None for no suggestion)."""
    if not options:
        return None
    quoted = [f"`{o}`" for o in options]
    if len(quoted) == 1:
        return f"did you mean {quoted[0]}?"
    return "did you mean " + ", ".join(quoted[:-1]) + f" or {quoted[-1]}?"
