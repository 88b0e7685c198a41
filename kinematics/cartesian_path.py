"""Tool paths for MOVES and MOVEC: position along a line or an arc, orientation by SLERP.

A path is parameterised by u in [0, 1]. Orientation is `scipy.spatial.transform.Slerp` between
the start and end frames; what the 5-DOF arm cannot follow of it is projected away later
(`orientation.project`) and the residual reported. `grid` picks the samples the path is checked
and timed on: spaced by length and by angle, so a long move or a large reorientation gets more
samples (a fixed step count, as in the paper's MOVES, misses both).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .arc import Arc
from .orientation import Orientation, rotation_angles


@dataclass(frozen=True)
class Resolution:
    """Sample spacing along a path: at most `length` metres and `angle` radians apart."""

    length: float = 0.001
    angle: float = math.radians(0.5)
    min_samples: int = 16
    max_samples: int = 20_000


PLAN_RESOLUTION = Resolution()


@dataclass(frozen=True)
class CartesianPath:
    start: np.ndarray  # (3,)
    end: np.ndarray  # (3,)
    start_rotation: np.ndarray  # (3, 3)
    end_rotation: np.ndarray  # (3, 3)
    arc: Arc | None = None  # None: a straight line

    @functools.cached_property
    def length(self) -> float:
        if self.arc is not None:
            return self.arc.length
        dx, dy, dz = (float(e) - float(s) for s, e in zip(self.start, self.end))
        return math.sqrt(dx * dx + dy * dy + dz * dz)  # the floats of `line_lengths`

    @functools.cached_property
    def angle(self) -> float:
        """Total reorientation (rad) between the start and end frames."""
        return float(rotation_angles(self.start_rotation[None], self.end_rotation[None])[0])

    def positions(self, u) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        if self.arc is not None:
            points = self.arc.point(u * self.arc.sweep)
            points[u >= 1.0] = self.end  # the target exactly
            return points
        points = self.start + u[:, None] * (self.end - self.start)
        points[u >= 1.0] = self.end
        return points

    @functools.cached_property
    def _slerp_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """R0, R0 K, R0 K² and the angle of the turn R0ᵀ R1 = exp(angle K) (K: unit axis)."""
        r0k, r0k2, angle = slerp_terms(self.start_rotation[None], self.end_rotation[None])
        return self.start_rotation, r0k[0], r0k2[0], float(angle[0])

    def rotations(self, u) -> np.ndarray:
        """SLERP between the start and end frames, (N, 3, 3): R0 exp(u log(R0ᵀ R1)), scipy's
        `Slerp` in closed form (Rodrigues), cheap enough to evaluate at every setpoint."""
        u = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), 0.0, 1.0)
        r0, r0k, r0k2, angle = self._slerp_terms
        if angle == 0.0:
            return np.broadcast_to(r0, (u.size, 3, 3)).copy()
        turn = u * angle
        return r0 + np.sin(turn)[:, None, None] * r0k + (1.0 - np.cos(turn))[:, None, None] * r0k2

    def grid(self, resolution: Resolution = PLAN_RESOLUTION) -> np.ndarray:
        """Sample parameters u (K,), 0 and 1 included, spaced by length and angle."""
        steps = max(self.length / resolution.length, self.angle / resolution.angle)
        if steps == 0.0:
            return unit_grid(1)
        return unit_grid(int(min(max(math.ceil(steps), resolution.min_samples), resolution.max_samples)))


def line(start, end, start_rotation, end_rotation) -> CartesianPath:
    return CartesianPath(np.asarray(start, dtype=float), np.asarray(end, dtype=float),
                         np.asarray(start_rotation, dtype=float), np.asarray(end_rotation, dtype=float))


def circular(arc: Arc, start_rotation, end_rotation) -> CartesianPath:
    return CartesianPath(np.asarray(arc.start, dtype=float), np.asarray(arc.end, dtype=float),
                         np.asarray(start_rotation, dtype=float), np.asarray(end_rotation, dtype=float),
                         arc)


@functools.lru_cache(maxsize=4096)
def unit_grid(intervals: int) -> np.ndarray:
    """`intervals` + 1 equally spaced parameters from 0 to 1, read-only: a program's thousands of
    paths share a few hundred grids, built once each."""
    u = np.linspace(0.0, 1.0, intervals + 1)
    u.flags.writeable = False
    return u


def sample_counts(lengths: np.ndarray, angles: np.ndarray, resolution: Resolution = PLAN_RESOLUTION) -> np.ndarray:
    """Intervals (P,) of the grids `CartesianPath.grid` gives paths of these lengths and turns."""
    steps = np.maximum(lengths / resolution.length, angles / resolution.angle)
    counts = np.minimum(np.maximum(np.ceil(steps), resolution.min_samples), resolution.max_samples)
    return np.where(steps == 0.0, 1, counts).astype(np.int64)


def line_lengths(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Lengths (P,) of straight lines from starts to ends (P, 3): the floats of `CartesianPath.length`."""
    d = ends - starts
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])


def slerp_terms(r0: np.ndarray, r1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R0 K, R0 K² and the angle (P,) of each turn R0ᵀ R1 = exp(angle K), K the skew matrix of
    the unit axis, for frames r0, r1 (P, 3, 3): SLERP in closed form (Rodrigues),
    R(u) = R0 + sin(u angle) R0 K + (1 - cos(u angle)) R0 K². Products summed in a fixed
    order, so one path and many at once give the same floats. No turn: K = 0."""
    angle = rotation_angles(r0, r1)

    def rel(i: int, k: int) -> np.ndarray:  # (R0ᵀ R1)_ik
        return r0[:, 0, i] * r1[:, 0, k] + r0[:, 1, i] * r1[:, 1, k] + r0[:, 2, i] * r1[:, 2, k]

    axis = np.stack((rel(2, 1) - rel(1, 2), rel(0, 2) - rel(2, 0), rel(1, 0) - rel(0, 1)), axis=-1)
    near_half_turn = np.flatnonzero(angle >= 3.0)  # the skew part vanishes there: scipy's log
    if near_half_turn.size:
        relative = np.einsum("pji,pjk->pik", r0[near_half_turn], r1[near_half_turn])
        axis[near_half_turn] = Orientation.from_matrix(relative).as_rotvec()
    norm = np.sqrt(axis[:, 0] * axis[:, 0] + axis[:, 1] * axis[:, 1] + axis[:, 2] * axis[:, 2])
    # a turn (1e-65 rad, say) below what the skew part can show is none
    none = (angle == 0.0) | ~(norm > 0.0)
    k = axis / np.where(none, 1.0, norm)[:, None]
    k[none] = 0.0
    angle = np.where(none, 0.0, angle)
    skew = np.zeros((r0.shape[0], 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]

    def times_skew(m: np.ndarray) -> np.ndarray:  # m K, summed j = 0, 1, 2 in order
        return (m[:, :, 0, None] * skew[:, None, 0, :] + m[:, :, 1, None] * skew[:, None, 1, :]
                + m[:, :, 2, None] * skew[:, None, 2, :])

    r0k = times_skew(r0)
    return r0k, times_skew(r0k), angle


def slerp_rotations(r0: np.ndarray, r0k: np.ndarray, r0k2: np.ndarray, angle: np.ndarray,
                    u: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """SLERP frames (N, 3, 3) at parameters u (N,) of the paths `owner` (N,), from the paths'
    terms of `slerp_terms` (r0, r0k, r0k2 (P, 3, 3), angle (P,)): `CartesianPath.rotations` for
    many paths at once, its operations in its order, in place where it can."""
    turn = np.clip(u, 0.0, 1.0) * angle[owner]
    out = np.take(r0, owner, axis=0)
    term = np.take(r0k, owner, axis=0)
    out += np.multiply(term, np.sin(turn)[:, None, None], out=term)
    term = np.take(r0k2, owner, axis=0, out=term)
    out += np.multiply(term, (1.0 - np.cos(turn))[:, None, None], out=term)
    still = np.flatnonzero(angle == 0.0)
    if still.size:  # exactly the start frame (adding zeros would turn -0.0 into 0.0)
        rows = np.flatnonzero(np.isin(owner, still))
        out[rows] = r0[owner[rows]]
    return out


@dataclass(frozen=True, eq=False)
class PathSamples:
    """The grids of P paths sampled at once, concatenated: path p has samples
    offsets[p]:offsets[p+1] and the midpoints between them at offsets[p] - p:offsets[p+1] - p - 1."""

    offsets: np.ndarray  # (P+1,)
    owner: np.ndarray  # (N,) the path of each sample
    u: np.ndarray  # (N,)
    positions: np.ndarray  # (N, 3)
    rotations: np.ndarray  # (N, 3, 3) the SLERP frames
    midpoints: np.ndarray  # (N - P, 3) the path's points halfway between neighbouring samples


def _ends(paths: list[CartesianPath]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Start and end points (P, 3) and frames (P, 3, 3) of paths, stacked."""
    return (np.array([p.start for p in paths], dtype=float).reshape(-1, 3),
            np.array([p.end for p in paths], dtype=float).reshape(-1, 3),
            np.array([p.start_rotation for p in paths], dtype=float).reshape(-1, 3, 3),
            np.array([p.end_rotation for p in paths], dtype=float).reshape(-1, 3, 3))


def path_extents(paths: list[CartesianPath]) -> tuple[np.ndarray, np.ndarray]:
    """`length` and `angle` (P,) of many paths in a few numpy steps, the same floats as each
    path's own (which are cached on the paths, so neither is computed twice)."""
    starts, ends, r0, r1 = _ends(paths)
    lengths = line_lengths(starts, ends)
    for k, p in enumerate(paths):
        if p.arc is not None:
            lengths[k] = p.length
    angles = rotation_angles(r0, r1)
    for p, length, angle in zip(paths, lengths.tolist(), angles.tolist()):
        vars(p).setdefault("length", length)  # as the cached properties compute them, bit for bit
        vars(p).setdefault("angle", angle)
    return lengths, angles


def sample_paths(paths: list[CartesianPath], resolution: Resolution = PLAN_RESOLUTION,
                 counts: np.ndarray | None = None) -> PathSamples:
    """`grid`, `positions`, `rotations` and the midpoints of many paths in one set of numpy
    steps: the same floats as each path alone gives (the same elementwise formulas), without
    numpy's per-call cost per path. The paths' `length` and `angle` are cached on them."""
    starts, ends, r0, r1 = _ends(paths)
    arcs = [k for k, p in enumerate(paths) if p.arc is not None]
    if counts is None:  # (else the caller's `sample_counts` of these paths)
        counts = sample_counts(*path_extents(paths), resolution)
    u = np.concatenate([unit_grid(c) for c in counts.tolist()])
    offsets = np.concatenate(([0], np.cumsum(counts + 1)))
    owner = np.repeat(np.arange(len(paths)), counts + 1)
    step = ends - starts
    positions = starts[owner] + u[:, None] * step[owner]
    at_end = u >= 1.0
    positions[at_end] = ends[owner[at_end]]
    inner = np.ones(u.size, dtype=bool)
    inner[offsets[1:] - 1] = False
    pair = np.flatnonzero(inner)
    middle = 0.5 * (u[pair] + u[pair + 1])
    midpoints = starts[owner[pair]] + middle[:, None] * step[owner[pair]]
    for k in arcs:
        a, b = int(offsets[k]), int(offsets[k + 1])
        positions[a:b] = paths[k].positions(u[a:b])
        midpoints[a - k:b - k - 1] = paths[k].positions(middle[a - k:b - k - 1])
    r0k, r0k2, turn = slerp_terms(r0, r1)
    rotations = slerp_rotations(r0, r0k, r0k2, turn, u, owner)
    return PathSamples(offsets, owner, u, positions, rotations, midpoints)
