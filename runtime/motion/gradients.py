"""dq/ds and d²q/ds² of many sampled paths at once, equal bit for bit to `np.gradient`.

The planner differentiates every MOVES/MOVEC path's joints along its grid (second-order
differences, `edge_order=2`). Called once per path that is two small numpy calls each of some
twenty steps; a program has thousands of paths. Here all paths are stacked and each step runs
once over all their rows, with numpy's own formulas in numpy's own order of operations
(including its switch to the uniform-spacing formula when a grid's steps are all equal), so the
results are the same floats.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def path_derivatives(joints: Sequence[np.ndarray], grids: Sequence[np.ndarray]
                     ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """dq/ds and d²q/ds² along each path (joints (K, n) on grid s (K,)): `np.gradient` twice,
    second order; zeros for a path of two samples (a line needs no curvature). A group's paths
    are stacked once: both differentiations run on the stack, and each path's results are views
    of it (slices, not a numpy split)."""
    dq: list[np.ndarray] = [None] * len(joints)  # type: ignore[list-item]
    d2q: list[np.ndarray] = [None] * len(joints)  # type: ignore[list-item]
    curved = []
    for k, s in enumerate(grids):
        if s.size > 2:
            curved.append(k)
        else:
            dq[k], d2q[k] = np.zeros_like(joints[k]), np.zeros_like(joints[k])
    start = 0
    while start < len(curved):  # groups of about GROUP_SAMPLES: bounded temporaries
        end, size = start, 0
        while end < len(curved) and (end == start or size + grids[curved[end]].size <= GROUP_SAMPLES):
            size += grids[curved[end]].size
            end += 1
        group = curved[start:end]
        start = end
        counts = np.array([grids[k].size for k in group])
        s = np.concatenate([grids[k] for k in group])
        weights = _Weights(s, counts)  # the grid's: the same for both differentiations
        first = weights.gradient(np.concatenate([joints[k] for k in group]))
        second = weights.gradient(first)
        bounds = np.concatenate(([0], np.cumsum(counts))).tolist()
        for k, b0, b1 in zip(group, bounds, bounds[1:]):
            dq[k], d2q[k] = first[b0:b1], second[b0:b1]
    return dq, d2q


GROUP_SAMPLES = 16_384  # path samples differentiated in one set of numpy steps


def gradients(values: Sequence[np.ndarray], grids: Sequence[np.ndarray]) -> list[np.ndarray]:
    """`np.gradient(v, s, axis=0, edge_order=2)` for each (v (K, n), s (K,)) pair, K >= 3."""
    if not values:
        return []
    counts = np.array([s.size for s in grids])
    out = _stacked(np.concatenate(values), np.concatenate(grids), counts)
    return np.split(out, np.cumsum(counts)[:-1])


def _stacked(f: np.ndarray, s: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """`gradients` of paths stacked: values f (sum K, n) on grids s (sum K,), K = counts."""
    return _Weights(s, counts).gradient(f)


class _Weights:
    """numpy's second-order difference weights of stacked grids (sum K,), K = counts, worked out
    once for any number of value arrays on them (the planner differentiates twice)."""

    def __init__(self, s: np.ndarray, counts: np.ndarray) -> None:
        if counts.min() < 3:
            raise ValueError("each path needs at least 3 samples for second-order differences")
        starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
        ends = starts + counts - 1
        dx = np.diff(s)  # across a boundary between paths: unused
        first_dx = dx[starts]
        # numpy takes a grid whose steps all equal its first as uniform (the scalar formulas)
        same = dx == np.repeat(first_dx, counts)[:-1]
        same[ends[:-1]] = True  # the step from one path into the next is not one of either's
        uniform = np.logical_and.reduceat(same, starts)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            dx1, dx2 = dx[:-1], dx[1:]
            self.a = (-(dx2) / (dx1 * (dx1 + dx2)))[:, None]
            self.b = ((dx2 - dx1) / (dx1 * dx2))[:, None]
            self.c = (dx1 / (dx2 * (dx1 + dx2)))[:, None]
        self.rows = np.flatnonzero(np.repeat(uniform, counts)[1:-1]) + 1
        self.step = np.repeat(first_dx, counts)[self.rows][:, None]
        self.dx, self.starts, self.ends, self.uniform = dx, starts, ends, uniform

    def gradient(self, f: np.ndarray) -> np.ndarray:
        """The derivative of f (sum K, n) along the grids: a f[i-1] + b f[i] + c f[i+1] inside
        (in that order of additions, in place: the same floats as the whole expression), the
        uniform formula on uniform grids, one-sided at the ends."""
        out = np.empty_like(f)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inner = out[1:-1]
            np.multiply(self.a, f[:-2], out=inner)
            term = self.b * f[1:-1]
            inner += term
            np.multiply(self.c, f[2:], out=term)
            inner += term
            rows = self.rows
            if rows.size:
                out[rows] = (f[rows + 1] - f[rows - 1]) / (2. * self.step)
            _edges(out, f, self.dx, self.starts, self.ends, self.uniform)
        return out


def _edges(out: np.ndarray, f: np.ndarray, dx: np.ndarray, starts: np.ndarray, ends: np.ndarray,
           uniform: np.ndarray) -> None:
    """numpy's second-order one-sided differences at both ends of every path."""
    u = uniform[:, None]
    h = dx[starts][:, None]
    dx1, dx2 = dx[starts][:, None], dx[starts + 1][:, None]
    a = np.where(u, -1.5 / h, -(2. * dx1 + dx2) / (dx1 * (dx1 + dx2)))
    b = np.where(u, 2. / h, (dx1 + dx2) / (dx1 * dx2))
    c = np.where(u, -0.5 / h, - dx1 / (dx2 * (dx1 + dx2)))
    out[starts] = a * f[starts] + b * f[starts + 1] + c * f[starts + 2]
    dx1, dx2 = dx[ends - 2][:, None], dx[ends - 1][:, None]
    a = np.where(u, 0.5 / h, (dx2) / (dx1 * (dx1 + dx2)))
    b = np.where(u, -2. / h, - (dx2 + dx1) / (dx1 * dx2))
    c = np.where(u, 1.5 / h, (2. * dx2 + dx1) / (dx2 * (dx1 + dx2)))
    out[ends] = a * f[ends - 2] + b * f[ends - 1] + c * f[ends]
