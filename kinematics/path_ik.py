"""Inverse kinematics along a sampled tool path, on one branch, continuous, with jumps detected.

The arm may not change branch inside a move: the branch is the one the move starts on, and each
joint is unwrapped along the path so roll never snaps by 2 pi. A point the branch cannot reach
(out of reach, past a joint limit) fails the path at that sample. A branch jump (the base
flipping as the tip crosses the base axis, the elbow snapping through a stretched arm) is caught
by the midpoint test: forward kinematics of the mid-point of two neighbouring joint samples must
lie on the path (moveit#3618 does the same).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .failure import FailureKind, IKFailure
from .forward import tip_positions
from .orientation import Orientation, rotation_angles
from .inverse import AXIS_EPS, LIMIT_EPS, REACH_EPS, TWO_PI, Solver, branch_raw, candidates
from .robot import ArmGeometry

JUMP_TOLERANCE = 0.001  # m: a joint-space midpoint this far off the path is a jump
JUMP_ANGLE = math.radians(1.0)  # rad: ... or whose tool frame turns this much out of the way
START_MATCH = 1e-6  # rad: how closely a branch must reproduce the start joints


@dataclass(frozen=True)
class PathSolution:
    joints: np.ndarray  # (K, 5), continuous along the path on `branch`
    branch: int
    failure_index: int | None  # first sample that cannot be reached on this branch
    failure: IKFailure | None
    jump_index: int | None  # first segment [i, i+1] whose midpoint leaves the path
    jump_deviation: float  # m, at jump_index: how far the joint-space midpoint's tip leaves the path
    jump_angle: float = 0.0  # rad, at jump_index: how far its tool frame turns out of the way

    @property
    def ok(self) -> bool:
        return self.failure is None and self.jump_index is None


def unwrap(values: np.ndarray) -> np.ndarray:
    """Remove 2 pi jumps along the last axis (numpy.unwrap without its generality, and cheaper).

    Adds whole turns to the values instead of re-summing their steps, so a track without jumps
    comes back bit for bit."""
    turns = -np.round(np.diff(values, axis=-1) * (1.0 / TWO_PI))
    out = values.copy()
    if turns.any():
        out[..., 1:] += TWO_PI * np.cumsum(turns, axis=-1)
    return out


def _tracks(solver: Solver, positions, pitch, roll, start, axis_base) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Continuous joint tracks (4, 5, K) of each branch anchored at the start, the reach excess
    (2, K), and the branches that reproduce the start joints."""
    k = positions.shape[0]
    base = np.full(k, start[0]) if axis_base is None else np.asarray(axis_base, dtype=float)
    raw, excess, _ = candidates(solver, positions, pitch, roll, base)
    tracks = unwrap(np.transpose(raw, (1, 0, 2)))  # (4, 5, K)
    start = np.asarray(start, dtype=float)
    shift = TWO_PI * np.round((start[None, :] - tracks[:, :, 0]) / TWO_PI)
    tracks += shift[:, :, None]
    error = np.abs(tracks[:, :, 0] - start[None, :]).max(axis=1)
    matching = [int(b) for b in np.argsort(error) if error[b] < START_MATCH]
    return tracks, excess, matching


def _first_failure(solver: Solver, track: np.ndarray, excess: np.ndarray, geometry: ArmGeometry):
    reach_tol = REACH_EPS * (geometry.a2 + geometry.a3)
    lower = np.array(solver.lower)[:, None]
    upper = np.array(solver.upper)[:, None]
    over = track - upper
    under = lower - track
    violation = np.maximum(over, under)  # (5, K)
    bad = (excess > reach_tol) | (violation.max(axis=0) > LIMIT_EPS)
    if not bad.any():
        return None, None
    i = int(np.argmax(bad))
    if excess[i] > reach_tol:
        return i, IKFailure(FailureKind.OUT_OF_REACH, float(excess[i]))
    j = int(np.argmax(violation[:, i]))
    side = over[j] if over[j, i] > 0 else under[j]
    limit = float(upper[j, 0] if over[j, i] > 0 else lower[j, 0])
    return i, IKFailure(FailureKind.JOINT_LIMIT, float(side.max()), j, limit)  # the worst along the path


def _first_jump(geometry: ArmGeometry, track: np.ndarray, midpoints: np.ndarray,
                on_axis: np.ndarray) -> tuple[int | None, float, float]:
    """First segment whose joint-space midpoint leaves the path: in position (its tip more than
    JUMP_TOLERANCE from the path's midpoint) or in orientation (its tool frame not between the
    frames at the two ends, by more than JUMP_ANGLE; a base flip with the tip on the axis moves
    no position, only the frame). A sample on the base axis (`on_axis`) takes its base angle
    from the path's frame; if that differs from its neighbour's by more than JUMP_ANGLE the base
    would have to turn with the tip standing still: a jump too."""
    return path_jumps(geometry, track, np.array([0, track.shape[1]]), midpoints, on_axis)[0]


def path_jumps(geometry: ArmGeometry, track: np.ndarray, offsets: np.ndarray, midpoints: np.ndarray,
               on_axis: np.ndarray, frames: np.ndarray | None = None,
               positions: np.ndarray | None = None) -> list[tuple[int | None, float, float]]:
    """`_first_jump` of many paths concatenated (path p: samples offsets[p]:offsets[p+1] of
    track (5, N) and on_axis (N,), and its segments' midpoints in order in midpoints) in one set
    of numpy steps over all their segments: the same elementwise arithmetic, so the same values;
    a program's thousands of short paths pay numpy's per-call cost once. `frames` (N, 3, 3):
    the tool frames of `track`, if the caller has them. With the path's `positions` (N, 3),
    the segments too short to jump (`quiet_segments`) are not measured."""
    counts = np.diff(offsets)
    out: list[tuple[int | None, float, float]] = [(None, 0.0, 0.0)] * counts.size
    n = track.shape[1]
    if n < 2:
        return out
    # step j joins samples j and j + 1, of one path or of two (ignored)
    inner = np.ones(n - 1, dtype=bool)
    inner[offsets[1:-1] - 1] = False
    if positions is not None:
        inner &= ~quiet_segments(geometry, track, positions, midpoints, inner)
    pair = np.flatnonzero(inner)
    if not pair.size:
        return out
    base_step = np.abs(track[0, pair + 1] - track[0, pair])
    turns_on_axis = (on_axis[pair] | on_axis[pair + 1]) & (base_step > JUMP_ANGLE)
    middle = 0.5 * (track[:, pair] + track[:, pair + 1])
    deviation = np.linalg.norm(tip_positions(geometry, middle.T) - midpoints[_midpoint_rows(offsets, pair)], axis=1)
    if frames is None:
        frames = track_frames(track)
    mid_frames = track_frames(middle)
    to_start = rotation_angles(frames[pair], mid_frames)
    to_end = rotation_angles(mid_frames, frames[pair + 1])
    detour = to_start + to_end - rotation_angles(frames[pair], frames[pair + 1])
    jumps = np.flatnonzero((deviation > JUMP_TOLERANCE) | (detour > JUMP_ANGLE) | turns_on_axis)
    if not jumps.size:
        return out
    owners = np.searchsorted(offsets, pair[jumps], side="right") - 1
    for i, p in zip(jumps.tolist(), owners.tolist()):
        if out[p][0] is None:
            out[p] = (int(pair[i]) - int(offsets[p]), float(deviation[i]),
                      float(max(to_start[i], to_end[i], base_step[i])))
    return out


def _midpoint_rows(offsets: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """The rows in the paths' midpoints (N - P, 3) of steps j (within a path: j, j + 1)."""
    return steps - (np.searchsorted(offsets, steps, side="right") - 1)


# A segment whose joints move this little (sum over the joints, rad) cannot jump: its joint-space
# midpoint stays within SHORT_SEGMENT_BEND R s² of the chord's midpoint (R: the arm's reach from
# the base axis, s: that sum; the tip's second derivative along the segment is at most 5.75 R s²,
# and a midpoint errs by an eighth of it), and its frame within about s²/8 of the geodesic
# between the ends' frames (the body angular velocity, at most s, changes by at most s² along
# the segment), so the detour is at most about s²/4: at s = QUIET_STEP 0.16 mm at the reach of
# 0.6 m and 6e-5 rad, against 1 mm and 0.017 rad. Held on random segments by
# tests/kinematics/test_path_jumps_bound.py.
QUIET_STEP = 0.015  # rad: also below JUMP_ANGLE, so a base turn on the axis is no jump either
SHORT_SEGMENT_BEND = 0.72


def quiet_segments(geometry: ArmGeometry, track: np.ndarray, positions: np.ndarray, midpoints: np.ndarray,
                   inner: np.ndarray) -> np.ndarray:
    """(N-1,) steps that provably pass the jump test (see QUIET_STEP), without measuring them:
    the test's decision, not its numbers (a jump is measured in full)."""
    step = np.abs(track[:, 1:] - track[:, :-1]).sum(axis=0)
    reach = geometry.a1 + geometry.a2 + geometry.a3 + abs(geometry.d5)
    chord = 0.5 * (positions[:-1] + positions[1:])
    sagitta = np.full(step.size, np.inf)  # the path's midpoint off the chord's (an arc's bulge)
    sagitta[inner] = np.linalg.norm(chord[inner] - midpoints, axis=1)
    bound = SHORT_SEGMENT_BEND * reach * step * step + sagitta
    return (step <= QUIET_STEP) & (bound <= 0.5 * JUMP_TOLERANCE)


def track_frames(track: np.ndarray) -> np.ndarray:
    """The tool frames (N, 3, 3) of joints (5, N): forward kinematics' rotations alone."""
    frames: np.ndarray = Orientation.from_acl(track[1] + track[2] + track[3], track[4], track[0]).as_matrix()
    return frames


def unwrap_paths(values: np.ndarray, offsets: np.ndarray, turning: np.ndarray | None = None) -> np.ndarray:
    """`unwrap` of each path's samples along the last axis (path p: offsets[p]:offsets[p+1]):
    the same floats as unwrapping each path alone. `turning` (P,): whether `unwrap` of the path
    alone would see a turn, when `values` are some of the rows it unwraps (default: these rows)."""
    out = values.copy()
    n = values.shape[-1]
    if n < 2:
        return out
    turns = -np.round(np.diff(values, axis=-1) * (1.0 / TWO_PI))
    cuts = offsets[1:-1] - 1  # from one path's last sample to the next one's first
    turns[..., cuts] = 0.0
    if turning is None:
        turning = _turning(turns != 0.0, offsets)
    if not turning.any():
        return out
    owner = np.repeat(np.arange(offsets.size - 1), np.diff(offsets))
    total = np.cumsum(turns, axis=-1)  # whole turns, exact in floating point
    before = np.concatenate((np.zeros(values.shape[:-1] + (1,)), total), axis=-1)[..., offsets[:-1]]
    receiving = owner[1:]  # step j adds to sample j + 1; a path's first sample gets nothing, as alone
    add = turning[receiving]
    add[cuts] = False
    np.add(out[..., 1:], TWO_PI * (total - before[..., receiving]), out=out[..., 1:], where=add)
    return out


def _turning(turned: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(P,) whether any row of `turned` (..., N-1), a step's turn test, is set in a path's steps."""
    steps = turned.reshape(-1, turned.shape[-1]).any(axis=0)
    out = np.zeros(offsets.size - 1, dtype=bool)
    out[np.repeat(np.arange(offsets.size - 1), np.diff(offsets))[1:][steps]] = True
    return out


@dataclass(frozen=True, eq=False)
class PathsSolution:
    """Many paths solved at once, for the common case: the one branch that reproduces the start
    reaches every sample within the limits. Paths where that does not hold (`clean` False) are
    for `solve_path` alone, which says what fails and tries every branch as it should."""

    track: np.ndarray  # (5, N) unclipped joints on each path's branch, continuous along it
    branch: np.ndarray  # (P,) the branch nearest each path's start joints
    clean: np.ndarray  # (P,) bool: exactly that branch reproduces the start, and reaches everything


def solve_paths(solver: Solver, geometry: ArmGeometry, offsets: np.ndarray, positions, pitch, roll,
                starts: np.ndarray, axis_base: np.ndarray) -> PathsSolution:
    """`solve_path` for P paths concatenated (path p: samples offsets[p]:offsets[p+1] of
    positions (N, 3), pitch, roll and axis_base (N,)) from start joints (P, 5): the same floats
    where a path is clean."""
    owner = np.repeat(np.arange(offsets.size - 1), np.diff(offsets))
    raw, excess, _ = candidates(solver, positions, pitch, roll, axis_base)  # (5, 4, N)
    first = offsets[:-1]
    at = starts.T[:, None, :]  # (5, 1, P)
    head = raw[:, :, first]  # unwrapping leaves a path's first sample as it is
    shift = TWO_PI * np.round((at - head) / TWO_PI)  # (5, 4, P)
    error = np.abs(head + shift - at).max(axis=0)  # (4, P)
    single = (error < START_MATCH).sum(axis=0) == 1
    branch = error.argmin(axis=0)
    cols = np.arange(owner.size)
    chosen = branch[owner]
    # `_tracks` unwraps all four branches and keeps one: only the chosen one is unwrapped here,
    # with the test for a turn (which decides whether a path's samples are added to) on all
    steps = np.diff(raw, axis=-1)
    steps[..., offsets[1:-1] - 1] = 0.0
    turning = _turning(~(np.abs(steps) * (1.0 / TWO_PI) <= 0.5), offsets)  # round() != 0, NaN too
    track = unwrap_paths(raw[:, chosen, cols], offsets, turning)  # (5, N)
    track += shift[:, branch, np.arange(first.size)][:, owner]
    reach_tol = REACH_EPS * (geometry.a2 + geometry.a3)
    violation = np.maximum(track - np.array(solver.upper)[:, None], np.array(solver.lower)[:, None] - track)
    bad = (excess[chosen >> 1, cols] > reach_tol) | (violation.max(axis=0) > LIMIT_EPS)
    failing = np.zeros(first.size, dtype=bool)
    failing[owner[bad]] = True
    return PathsSolution(track, branch, single & ~failing)


def solve_path(solver: Solver, geometry: ArmGeometry, positions, pitch, roll, midpoints,
               start, axis_base=None) -> PathSolution:
    """Joints along a path sampled at `positions` (K, 3) with ACL pitch/roll (K,), starting from
    the joints `start`; `midpoints` (K-1, 3) are the path's points halfway between samples.
    `axis_base` (K,): the base angle where a sample is on the base axis (the azimuth of the
    path's frame there, `OrientationProjection.azimuth`); default the start's base angle."""
    positions = np.asarray(positions, dtype=float)
    tracks, excess, matching = _tracks(solver, positions, np.asarray(pitch, float),
                                       np.asarray(roll, float), start, axis_base)
    if not matching:  # the start joints do not produce the path's first pose
        raise ValueError("the path does not start at the pose of the start joints")
    on_axis = np.hypot(positions[:, 0], positions[:, 1]) < AXIS_EPS
    best = None
    for b in matching:
        index, failure = _first_failure(solver, tracks[b], excess[b // 2], geometry)
        jump, deviation, angle = (None, 0.0, 0.0) if failure else _first_jump(geometry, tracks[b], midpoints, on_axis)
        solution = PathSolution(tracks[b].T.copy(), b, index, failure, jump, deviation, angle)
        if solution.ok:
            return solution
        progress = min(x for x in (index, jump, math.inf) if x is not None)
        if best is None or progress > best[0]:
            best = (progress, solution)
    assert best is not None  # `matching` is not empty
    return best[1]


def solve_on_branch(solver: Solver, positions, pitch, roll, branch: int, seeds,
                    axis_base=None) -> tuple[np.ndarray, np.ndarray]:
    """Joints (N, 5) of poses on one branch, each joint on the winding nearest its seed (N, 5);
    `axis_base` (N,) is the base angle for tips on the base axis (default: the seeds').

    For sampling a path between the samples `solve_path` already followed: the seeds are the
    neighbouring solutions, so the result continues them exactly. Returns (joints, reachable).
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    seeds = np.asarray(seeds, dtype=float).reshape(-1, 5)
    raw, excess = branch_raw(solver, positions, np.asarray(pitch, float), np.asarray(roll, float),
                             branch, seeds[:, 0] if axis_base is None else axis_base)
    values = raw.T  # (N, 5)
    joints = values + TWO_PI * np.round((seeds - values) / TWO_PI)
    reachable = excess <= REACH_EPS * (solver.a2 + solver.a3)
    return joints, reachable
