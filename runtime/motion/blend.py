"""Fly-by zones: a move that ends in a zone leaves its path inside the zone and joins the next
move smoothly, and the moves around every blend are timed together as one path.

A run of moves joined by zones is a *chain*. Each move is sampled along its own path (a MOVES or
MOVEC: the samples the check followed; a MOVEJ or HOME: the straight line in joint space), cut
where it enters the zone of the move before it and where it enters its own zone (at the path
sample that is within the zone along the path, so the cut point is inside the zone sphere), and
the cut corners are replaced by blends:

* between two Cartesian moves (MOVES, MOVEC) a cubic Bezier of the tool tip whose four control
  points all lie inside the zone sphere around the corner (so the curve does too: a Bezier stays
  in the convex hull of its control points), tangent to both paths, resampled by arc length,
  with pitch and roll by cubic Hermite between the two paths' values and slopes, solved on the
  arm's branch and checked like every path (reach, joint limits, branch jumps);
* where a joint move (MOVEJ, HOME) is involved, a cubic Hermite in joint space between the two
  cut points with the two moves' joint slopes, checked against the joint limits.

The whole chain has one path parameter s, "seconds at the requested speed" (a Cartesian piece:
arc length over its tool speed; a joint piece: its share of the time the slowest joint needs at
SPEED), so one cap ds/dt <= 1 holds every request, and the existing time-optimal path timing
(runtime.motion.path_timing, TOPP-RA, rest to rest) times the chain within the joint velocity
and acceleration limits. Position and velocity are continuous through every blend because the
geometry is C1 in s and the timing's ds/dt is continuous. The planner cuts the timed chain into
`Window`s on the tick grid: the moves (shortened) and the blends between them, each one segment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence, cast

import numpy as np
from numpy.typing import ArrayLike

from kinematics.robot import RobotModel
from lang import ir
from lang.diagnostics import Diagnostic, Label, Severity
from lang.source import Span

from .motions import Motion, Sample
from .path_timing import PathTiming, PathTimingProblem
from .targets import Step

LIMIT_MARGIN = 0.995  # as the planner: aim a hair inside every limit
SAMPLE_LENGTH = 0.001  # m between blend samples (the planner's path resolution)
SAMPLE_ANGLE = math.radians(0.5)  # rad of joint motion between samples of a joint piece
BLEND_ANGLE = math.radians(0.05)  # ... and of a joint-space blend (a cubic: finer, so the
# Hermite interpolation between samples follows the slopes the timing used)
MIN_SAMPLES = 16
BLEND_TURN = math.radians(0.5)  # rad the tool's direction may turn between blend samples
GRADING = 2.0  # neighbouring grid intervals of a chain differ by at most this factor
REVERSAL = math.radians(175.0)  # a corner turning back further than this cannot be blended
SHRINK_TRIES = 4  # a blend that fails its check is halved this many times before it is dropped
SPEED_DIP = 0.5  # W057 below this share of the requested tool speed inside a Cartesian blend
STOPS = (ir.Delay, ir.Grip, ir.SetOutput, ir.WaitInput)  # instructions that stop the arm
MOVES = (ir.MoveJ, ir.MoveS, ir.MoveC, ir.Home)
NAMES = {ir.MoveJ: "MOVEJ", ir.MoveS: "MOVES", ir.MoveC: "MOVEC", ir.Home: "HOME"}


# --- what the rest of the runtime reads ------------------------------------------------------


@dataclass(frozen=True)
class Blend:
    """One blend as planned: between the move at step `index` and the one at `next_index`."""

    index: int  # step (instruction) index of the move that ends in the zone
    next_index: int  # the move it joins
    kinds: tuple[str, str]  # "MOVES", "MOVEC", "MOVEJ", "HOME"
    zone: float  # m, as written
    used: float  # m, after any shortening (W059); equal to `zone` normally
    corner: tuple[float, float, float]  # m: the target the blend flies by
    max_distance: float  # m: the blended tool path's largest distance from the corner
    closest: float  # m: its closest approach to the corner
    start_tick: int = 0  # filled in by the planner
    end_tick: int = 0
    saved: float = 0.0  # s this blend saves against stopping at the corner (see `plan_chains`)
    min_tool_speed: float | None = None  # m/s inside the blend (Cartesian pairs)


@dataclass(frozen=True, eq=False)
class Window:
    """A stretch [offset, offset + duration] of a longer motion, queried from its own start: the
    moves and blends of a chain are windows of the chain's one timed motion. Unlike the other
    motions a window may start or end moving (where it meets a blend)."""

    motion: Motion
    offset: float  # s into `motion`
    duration: float

    def at(self, t: ArrayLike) -> Sample:
        t = np.minimum(np.maximum(np.atleast_1d(np.asarray(t, dtype=float)), 0.0), self.duration)
        return self.motion.at(t + self.offset)


@dataclass(frozen=True, eq=False)
class ChainMotion:
    """A chain timed as one path: joints on a grid of s, cubic Hermite between the samples (C1,
    with the slopes dq/ds the timing used), rest at both ends."""

    s: np.ndarray  # (K,) strictly increasing
    joints: np.ndarray  # (K, 5)
    dq_ds: np.ndarray  # (K, 5)
    d2q_ds2: np.ndarray  # (K, 5)
    timing: PathTiming

    @property
    def duration(self) -> float:
        return self.timing.duration

    def at(self, t: ArrayLike) -> Sample:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, sd, sdd = self.timing.at(np.minimum(np.maximum(t, 0.0), self.duration))
        s = np.minimum(np.maximum(s, self.s[0]), self.s[-1])
        right = np.minimum(np.maximum(np.searchsorted(self.s, s, side="right"), 1), self.s.size - 1)
        left = right - 1
        h = (self.s[right] - self.s[left])[:, None]
        w = ((s - self.s[left])[:, None]) / h
        q0, q1 = self.joints[left], self.joints[right]
        m0, m1 = self.dq_ds[left] * h, self.dq_ds[right] * h
        w2, w3 = w * w, w * w * w
        q = ((2 * w3 - 3 * w2 + 1) * q0 + (w3 - 2 * w2 + w) * m0 + (-2 * w3 + 3 * w2) * q1
             + (w3 - w2) * m1)
        d1 = self.dq_ds[left] + (self.dq_ds[right] - self.dq_ds[left]) * w
        d2 = self.d2q_ds2[left] + (self.d2q_ds2[right] - self.d2q_ds2[left]) * w
        qd = d1 * sd[:, None]
        qdd = d2 * (sd * sd)[:, None] + d1 * sdd[:, None]
        end = t >= self.duration
        q[end] = self.joints[-1]
        q[t <= 0.0] = self.joints[0]
        return q, qd, qdd

    def time_at(self, s: ArrayLike) -> np.ndarray:
        """The times at which the chain passes path parameters s (grid points: exact)."""
        out: np.ndarray = np.interp(np.asarray(s, dtype=float), self.timing.s, self.timing.times)
        return out


# --- a move sampled for blending ---------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Track:
    """A move's samples on its own s (seconds at the requested speed from the move's start)."""

    step: int
    cartesian: bool
    s: np.ndarray  # (K,)
    joints: np.ndarray  # (K, 5)
    tips: np.ndarray  # (K, 3)
    arc: np.ndarray  # (K,) tool arc length from the start, m
    speed: float  # m/s requested (Cartesian), 0 for a joint move
    pitch: np.ndarray | None = None  # Cartesian moves: the followed path's pitch and roll
    roll: np.ndarray | None = None

    @property
    def length(self) -> float:
        return float(self.arc[-1])


def _arc(tips: np.ndarray) -> np.ndarray:
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(tips, axis=0), axis=1))))


def track_of(step: Step, index: int, robot: RobotModel, arm: Any, tool_speed: float | None) -> Track:
    """The samples of one checked move (`tool_speed` for MOVES/MOVEC, m/s)."""
    instruction = step.instruction
    if isinstance(instruction, (ir.MoveS, ir.MoveC)):
        followed = step.path
        assert followed is not None and tool_speed is not None  # a checked path move
        tips = followed.path.positions(followed.u)
        arc = followed.u * followed.path.length
        return Track(index, True, arc / tool_speed, np.asarray(followed.joints, dtype=float), tips,
                     arc, tool_speed, np.asarray(followed.pitch), np.asarray(followed.roll))
    start, end = np.asarray(step.start, dtype=float), np.asarray(step.end, dtype=float)
    own = cast(Any, instruction).speed
    fraction = step.speed if own is None or own.fraction is None else own.fraction
    limits = np.asarray(robot.max_speeds) * fraction * LIMIT_MARGIN
    seconds = float(np.max(np.abs(end - start) / limits))
    count = max(MIN_SAMPLES, math.ceil(float(np.max(np.abs(end - start))) / SAMPLE_ANGLE))
    lam = np.linspace(0.0, 1.0, count + 1)
    joints = start + lam[:, None] * (end - start)
    tips = arm.tip(joints)
    tip_arc = _arc(tips)
    finer = math.ceil(tip_arc[-1] / SAMPLE_LENGTH)
    if finer > count:  # long tool travel for little joint motion: sample by length too
        lam = np.linspace(0.0, 1.0, finer + 1)
        joints = start + lam[:, None] * (end - start)
        tips = arm.tip(joints)
        tip_arc = _arc(tips)
    return Track(index, False, lam * seconds, joints, tips, tip_arc, 0.0)


def _slopes(track: Track) -> np.ndarray:
    if track.s.size < 3 or track.s[-1] <= 0:
        return np.zeros_like(track.joints)
    out: np.ndarray = np.gradient(track.joints, track.s, axis=0, edge_order=2)
    return out


def _tangent(track: Track, i: int) -> np.ndarray:
    """Unit direction of the tool path at sample i (along the motion)."""
    j0, j1 = max(i - 1, 0), min(i + 1, track.arc.size - 1)
    d = track.tips[j1] - track.tips[j0]
    n = np.linalg.norm(d)
    return d / n if n > 0 else np.zeros(3)


def exit_index(track: Track, zone: float) -> int:
    """The first sample within `zone` of the end, along the path (inside the zone sphere)."""
    return int(np.searchsorted(track.arc, track.length - zone, side="left"))


def entry_index(track: Track, zone: float) -> int:
    """The last sample within `zone` of the start, along the path."""
    return int(np.searchsorted(track.arc, zone, side="right")) - 1


# --- blend geometry ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BlendPiece:
    """The samples of one blend: joints on a local s from 0 (the first move's cut) to `length`."""

    s: np.ndarray  # (K,) from 0
    joints: np.ndarray  # (K, 5), first = the first move's cut sample, last = the next move's
    tips: np.ndarray  # (K, 3)
    speeds: np.ndarray | None  # (K,) m/s requested along a Cartesian blend


@dataclass(frozen=True)
class BlendFailure:
    reason: str  # "unreachable", "joint limit", "branch jump", "reversal", "outside the zone"


def _hermite(p0: Any, m0: Any, p1: Any, m1: Any, w: np.ndarray) -> Any:
    w = w[:, None] if np.ndim(p0) else w
    w2, w3 = w * w, w * w * w
    return ((2 * w3 - 3 * w2 + 1) * p0 + (w3 - 2 * w2 + w) * m0 + (-2 * w3 + 3 * w2) * p1
            + (w3 - w2) * m1)


def _bezier_points(corner: np.ndarray, p0: np.ndarray, t0: np.ndarray, p3: np.ndarray,
                   t3: np.ndarray) -> np.ndarray:
    """Control points of the blend's tool curve, all inside the sphere through the farther cut
    point around the corner: P1 = P0 + a t0 with a = 2/3 t0·(C - P0) gives |P1 - C|² = |P0 - C|²
    - 8/9 (t0·(C - P0))² (and likewise for P2)."""
    a = (2.0 / 3.0) * max(float(np.dot(t0, corner - p0)), 0.0)
    b = (2.0 / 3.0) * max(float(np.dot(t3, p3 - corner)), 0.0)
    return np.array([p0, p0 + a * t0, p3 - b * t3, p3])


def _bezier(control: np.ndarray, w: np.ndarray) -> np.ndarray:
    w = w[:, None]
    v = 1.0 - w
    return cast(np.ndarray, v ** 3 * control[0] + 3 * v * v * w * control[1] + 3 * v * w * w * control[2]
            + w ** 3 * control[3])


def cartesian_blend(a: Track, ia: int, b: Track, ib: int, corner: np.ndarray, solver: Any,
                    geometry: Any) -> BlendPiece | BlendFailure:
    """The Bezier blend from sample ia of `a` to sample ib of `b`, solved on a's branch."""
    from kinematics.path_ik import solve_path

    t0, t3 = _tangent(a, ia), _tangent(b, ib)
    if float(np.dot(t0, t3)) < math.cos(REVERSAL):
        return BlendFailure("reversal")
    control = _bezier_points(corner, a.tips[ia], t0, b.tips[ib], t3)
    # Samples spaced by length (SAMPLE_LENGTH) and by how far the direction turns (BLEND_TURN),
    # whichever is finer there: a sharp corner's curvature gathers at the apex.
    dense = np.linspace(0.0, 1.0, 4001)
    points = _bezier(control, dense)
    steps = np.diff(points, axis=0)
    step_length = np.linalg.norm(steps, axis=1)
    cumulative = np.concatenate(([0.0], np.cumsum(step_length)))
    length = float(cumulative[-1])
    unit = steps / np.maximum(step_length, 1e-300)[:, None]
    turning = np.arccos(np.clip(np.einsum("ij,ij->i", unit[:-1], unit[1:]), -1.0, 1.0))
    cost = np.concatenate(([0.0], np.cumsum(step_length / SAMPLE_LENGTH
                                            + np.r_[turning, 0.0] / BLEND_TURN)))
    count = max(MIN_SAMPLES, math.ceil(float(cost[-1])))
    w = np.interp(np.linspace(0.0, float(cost[-1]), count + 1), cost, dense)
    arc = np.interp(w, dense, cumulative)
    positions = _bezier(control, w)
    positions[0], positions[-1] = a.tips[ia], b.tips[ib]
    assert a.pitch is not None and a.roll is not None and b.pitch is not None and b.roll is not None
    # pitch and roll as cubic Hermite in arc length between the two paths' values and slopes
    ends = []
    for track, i in ((a, ia), (b, ib)):
        pitch, roll = cast(np.ndarray, track.pitch), cast(np.ndarray, track.roll)
        grads = [np.gradient(values, track.arc, edge_order=1)[i] if track.arc.size > 2 else 0.0
                 for values in (pitch, roll)]
        ends.append((np.array([pitch[i], roll[i]]), np.array(grads) * length))
    (v0, m0), (v1, m1) = ends
    v1 = v1 + 2 * math.pi * np.round((v0 - v1) / (2 * math.pi))
    angles = _hermite(v0, m0, v1, m1, arc / length if length > 0 else arc)
    mid_arc = 0.5 * (arc[:-1] + arc[1:])
    midpoints = _bezier(control, np.interp(mid_arc, cumulative, dense))
    solution = solve_path(solver, geometry, positions, angles[:, 0], angles[:, 1], midpoints,
                          tuple(a.joints[ia]))
    if solution.failure is not None:
        kind = solution.failure.kind.name.lower()
        return BlendFailure("joint limit" if "limit" in kind else "unreachable")
    if solution.jump_index is not None:
        return BlendFailure("branch jump")
    joints = np.asarray(solution.joints, dtype=float)
    if float(np.max(np.abs(joints[-1] - b.joints[ib]))) > 1e-6:
        return BlendFailure("branch jump")
    joints[-1] = b.joints[ib]
    speeds = a.speed + (b.speed - a.speed) * (arc / length if length > 0 else arc)
    ds = np.diff(arc) / (0.5 * (speeds[:-1] + speeds[1:]))
    s = np.concatenate(([0.0], np.cumsum(ds)))
    return BlendPiece(s, joints, positions, speeds)


def joint_blend(a: Track, ia: int, b: Track, ib: int, arm: Any, robot: RobotModel, zone: float
                ) -> BlendPiece | BlendFailure:
    """The joint-space Hermite blend from sample ia of `a` to sample ib of `b` over the s-length
    the two cuts removed, with both moves' slopes dq/ds at the cuts."""
    length = float((a.s[-1] - a.s[ia]) + (b.s[ib] - b.s[0]))
    q0, q1 = a.joints[ia], b.joints[ib]
    m0, m1 = _slopes(a)[ia] * length, _slopes(b)[ib] * length
    turn = float(np.max(np.abs(q1 - q0))) + float(np.max(np.abs(m0 - m1)))
    count = max(MIN_SAMPLES, math.ceil(turn / BLEND_ANGLE))
    w = np.linspace(0.0, 1.0, count + 1)
    joints = _hermite(q0, m0, q1, m1, w)
    joints[0], joints[-1] = q0, q1
    lower, upper = np.asarray(robot.lower), np.asarray(robot.upper)
    if np.any(joints < lower - 1e-9) or np.any(joints > upper + 1e-9):
        return BlendFailure("joint limit")
    tips = arm.tip(joints)
    count_l = math.ceil(float(_arc(tips)[-1]) / SAMPLE_LENGTH)
    if count_l > count:  # sample by tool length too
        w = np.linspace(0.0, 1.0, count_l + 1)
        joints = _hermite(q0, m0, q1, m1, w)
        joints[0], joints[-1] = q0, q1
        tips = arm.tip(joints)
    # the tool stays within the zone here too (a Cartesian blend does by construction)
    if float(np.max(np.linalg.norm(tips - a.tips[-1], axis=1))) > zone + 1e-9:
        return BlendFailure("outside the zone")
    return BlendPiece(w * length, joints, tips, None)


def graded(s: np.ndarray, q: np.ndarray, rounds: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """The chain's grid with every interval at most GRADING times its neighbours (a move's 1 mm
    samples next to a tight blend's 0.05 mm ones are split, midpoints on the cubic Hermite the
    motion samples): the timing holds the limits at grid points and interpolates d²q/ds²
    between them, which across a sudden change of spacing let sampled accelerations pass it."""
    for _ in range(rounds):
        h = np.diff(s)
        if h.size < 2:
            break
        neighbour = np.minimum(np.r_[np.inf, h[:-1]], np.r_[h[1:], np.inf])
        split = np.flatnonzero(h > GRADING * neighbour)
        if split.size == 0:
            break
        slopes = np.gradient(q, s, axis=0, edge_order=2)
        m0, m1 = slopes[split] * h[split, None], slopes[split + 1] * h[split, None]
        middle = _hermite(q[split], m0, q[split + 1], m1, np.full(split.size, 0.5))
        s = np.insert(s, split + 1, s[split] + 0.5 * h[split])
        q = np.insert(q, split + 1, middle, axis=0)
    return s, q


# --- the program walk: which moves blend, and the checks ----------------------------------------


@dataclass(frozen=True)
class Chain:
    """Moves joined by blends: `steps` in order, `blends[k]` joins steps[k] and steps[k + 1]."""

    steps: tuple[int, ...]
    instructions: tuple[ir.Instruction, ...]
    blends: tuple[Blend, ...]
    motion: ChainMotion
    boundaries: tuple[float, ...]  # s of every cut, in order: move 0 end, blend 0 end, ...
    standalone: tuple[float, ...] = field(default=())  # s: each move timed alone (same geometry)


@dataclass(frozen=True)
class ChainPlan:
    chains: tuple[Chain, ...]
    diagnostics: tuple[Diagnostic, ...]


def _mm(v: float) -> str:
    return f"{v * 1000:.1f}"


def _next_timed(steps: Sequence[Step], i: int) -> int | None:
    """The next instruction after i that takes time or stops the arm (SPEED takes none)."""
    for j in range(i + 1, len(steps)):
        if not isinstance(steps[j].instruction, ir.SetSpeed):
            return j
    return None


class _Reporter:
    """Diagnostics once per (code, line): a zone in a loop body is one finding, not one a pass."""

    def __init__(self) -> None:
        self.found: dict[tuple[str, Span], Diagnostic] = {}
        self.counts: dict[tuple[str, Span], int] = {}

    def add(self, code: str, severity: Severity, instruction: ir.Instruction, message: str,
            label: str, notes: tuple[str, ...] = (), help_text: str | None = None,
            fix: tuple[tuple[str, object], ...] = ()) -> None:
        key = (code, instruction.origin.span)
        self.counts[key] = self.counts.get(key, 0) + 1
        if key in self.found:
            return
        self.found[key] = Diagnostic(code, severity, message, Label(instruction.origin.span, label),
                                     (), notes, help_text, fix, instruction.origin.chain)

    def all(self) -> tuple[Diagnostic, ...]:
        from dataclasses import replace

        out = []
        for key, d in self.found.items():
            more = self.counts[key] - 1
            if more:
                d = replace(d, notes=d.notes + (f"the same in {more} more execution(s) of this line",))
            out.append(d)
        return tuple(out)


def _stop_name(instruction: ir.Instruction | None) -> str:
    if instruction is None:
        return "the end of the program"
    if isinstance(instruction, ir.Delay):
        return "a DELAY"
    if isinstance(instruction, ir.Grip):
        return "CLOSE" if instruction.close else "OPEN"
    if isinstance(instruction, ir.SetOutput):
        return "SET OUT"
    if isinstance(instruction, ir.WaitInput):
        return "a WAIT"
    return type(instruction).__name__


def plan_chains(steps: Sequence[Step], robot: RobotModel, tool_speeds: dict[int, float]
                ) -> ChainPlan:
    """Every blend of the program, checked, and the chains they make, timed.

    `tool_speeds`: the requested tool speed (m/s) of every MOVES/MOVEC step. E057 (overlapping
    zones) stops here with no chains; W058 and W059 say where a zone is not flown by."""
    from kinematics import Arm, Solver

    report = _Reporter()
    zoned = [i for i, st in enumerate(steps) if isinstance(move := st.instruction, MOVES) and move.zone > 0]
    if not zoned:
        return ChainPlan((), ())
    arm = Arm.from_model(robot)
    solver = Solver.from_model(robot)
    tracks: dict[int, Track] = {}

    def track(i: int) -> Track:
        if i not in tracks:
            tracks[i] = track_of(steps[i], i, robot, arm, tool_speeds.get(i))
        return tracks[i]

    pairs: list[tuple[int, int]] = []
    for i in zoned:
        move = steps[i].instruction
        j = _next_timed(steps, i)
        nxt = steps[j].instruction if j is not None else None
        if j is None or not isinstance(nxt, MOVES):
            report.add("W058", Severity.WARNING, move,
                       f"zone ignored: the move is followed by {_stop_name(nxt)}, which stops the "
                       f"arm, so it ends at its target as FINE",
                       "ends in a zone before a stop",
                       notes=("a DELAY, OPEN, CLOSE, SET OUT, WAIT and the end of the program all "
                              "need the arm at rest at the target",),
                       help_text="write ZONE FINE on this move (or give the zone to a move that is "
                                 "followed by another move)")
            continue
        zone = cast(Any, move).zone
        a, b = track(i), track(j)
        limit = 0.5 * min(a.length, b.length)
        if zone > limit + 1e-12:
            fits = math.floor(limit * 1e4 + 1e-6) / 10.0  # mm, rounded down to 0.1 mm
            short, which = (a, "this move") if a.length <= b.length else (b, "the next move")
            report.add("E057", Severity.ERROR, move,
                       f"zone {_mm(zone)} mm overlaps: it is more than half of {which} "
                       f"({_mm(short.length)} mm of tool travel)",
                       "zone too large for the moves around it",
                       notes=(f"this move is {_mm(a.length)} mm, the next ({NAMES[type(nxt)]} at "
                              f"line {nxt.origin.span.line}) {_mm(b.length)} mm; a zone may use at "
                              "most half of each, so neighbouring blends never overlap",),
                       help_text=(f"the largest zone that works here is {fits:g} mm: write ZONE "
                                  f"{fits:g} mm" if fits > 0 else
                                  "a move with no tool travel cannot be blended: write ZONE FINE"),
                       fix=(("zone_mm", fits),))
            continue
        pairs.append((i, j))
    diagnostics = report.all()
    if any(d.is_error for d in diagnostics):
        return ChainPlan((), diagnostics)
    pieces: dict[int, tuple[BlendPiece, int, int, float]] = {}  # i -> piece, cut a, cut b, used
    for i, j in pairs:
        made = _make_blend(steps, i, j, track(i), track(j), arm, solver, robot, report)
        if made is not None:
            pieces[i] = made
    chains = _chains(steps, pieces, tracks, robot, report)
    return ChainPlan(chains, report.all())


def _corner(track: Track) -> np.ndarray:
    return cast(np.ndarray, track.tips[-1])


def _make_blend(steps: Sequence[Step], i: int, j: int, a: Track, b: Track, arm: Any, solver: Any,
                robot: RobotModel, report: _Reporter) -> tuple[BlendPiece, int, int, float] | None:
    """The blend at the end of move i (or None, reported), halving the zone while its path fails."""
    move = steps[i].instruction
    zone = cast(Any, move).zone
    corner = _corner(a)
    reason = ""
    for attempt in range(SHRINK_TRIES + 1):
        used = zone / (2 ** attempt)
        ia, ib = exit_index(a, used), entry_index(b, used)
        if ia >= a.s.size - 1 or ib <= 0:  # the zone is finer than the samples: nothing to cut
            reason = "the zone is shorter than one path sample"
            break
        if a.cartesian and b.cartesian:
            piece = cartesian_blend(a, ia, b, ib, corner, solver, robot.geometry)
        else:
            piece = joint_blend(a, ia, b, ib, arm, robot, used)
        if isinstance(piece, BlendPiece):
            if attempt:
                report.add("W059", Severity.WARNING, move,
                           f"blend shortened to {_mm(used)} mm of the {_mm(zone)} mm zone: the "
                           f"blended path with the full zone has a {reason}",
                           "zone shortened", help_text=f"write ZONE {math.floor(used * 1e4 + 1e-6) / 10:g} mm "
                           "to say so, or move the corner",
                           fix=(("zone_mm", math.floor(used * 1e4 + 1e-6) / 10),))
            return piece, ia, ib, used
        reason = {"unreachable": "point out of reach", "joint limit": "joint outside its limits",
                  "branch jump": "branch jump (a singularity inside the zone)",
                  "reversal": "reversal",
                  "outside the zone": "tool path that leaves the zone"}[piece.reason]
        if piece.reason == "reversal":
            report.add("W059", Severity.WARNING, move,
                       "blend prevented: the path turns back on itself at this target (more than "
                       f"{math.degrees(REVERSAL):.0f} deg), which no smooth blend inside the zone "
                       "can follow, so the arm stops here as at FINE",
                       "the next move reverses this one",
                       help_text="write ZONE FINE on this move")
            return None
    report.add("W059", Severity.WARNING, move,
               f"blend prevented: even a {_mm(zone / 2 ** SHRINK_TRIES)} mm blend has a {reason}, "
               "so the arm stops at this target as at FINE", "zone not flown by",
               help_text="write ZONE FINE on this move, or move the corner away from the limit")
    return None


def _chains(steps: Sequence[Step], pieces: dict[int, tuple[BlendPiece, int, int, float]],
            tracks: dict[int, Track], robot: RobotModel, report: _Reporter) -> tuple[Chain, ...]:
    """Consecutive blended moves joined into chains, each timed as one path (with every member
    also timed alone, for the time each blend saves)."""
    from .path_timing import plan_path_timings

    groups: list[list[int]] = []
    for i in sorted(pieces):
        j = _next_timed(steps, i)
        assert j is not None  # a blend has a move after it
        if groups and groups[-1][-1] == i:
            groups[-1].append(j)
        else:
            groups.append([i, j])
    built: list[Any] = []
    problems: list[PathTimingProblem] = []
    vmax = np.asarray(robot.max_speeds) * LIMIT_MARGIN
    amax = np.asarray(robot.max_accels) * LIMIT_MARGIN
    for group in groups:
        s_parts: list[np.ndarray] = []
        q_parts: list[np.ndarray] = []
        boundaries: list[float] = []
        blends: list[Blend] = []
        offset = 0.0
        start_sample = 0
        for k, i in enumerate(group):
            t = tracks[i]
            last = k == len(group) - 1
            end_sample = t.s.size - 1 if last else pieces[i][1]
            local = t.s[start_sample:end_sample + 1] - t.s[start_sample]
            skip = 1 if s_parts else 0  # the first sample is the blend's last
            s_parts.append(offset + local[skip:])
            q_parts.append(t.joints[start_sample + skip:end_sample + 1])
            offset += float(local[-1])
            boundaries.append(offset)
            if last:
                break
            piece, ia, ib, used = pieces[i]
            s_parts.append(offset + piece.s[1:])
            q_parts.append(piece.joints[1:])
            offset += float(piece.s[-1])
            boundaries.append(offset)
            start_sample = ib
            corner = _corner(t)
            distance = np.linalg.norm(piece.tips - corner, axis=1)
            a_ins, b_ins = steps[i].instruction, steps[group[k + 1]].instruction
            x, y, z = (float(v) for v in corner)
            blends.append(Blend(i, group[k + 1], (NAMES[type(a_ins)], NAMES[type(b_ins)]),
                                cast(Any, a_ins).zone, used, (x, y, z),
                                float(distance.max()), float(distance.min())))
        s, q = graded(np.concatenate(s_parts), np.concatenate(q_parts))
        dq = np.gradient(q, s, axis=0, edge_order=2)
        d2q = np.gradient(dq, s, axis=0, edge_order=2)
        built.append((group, s, q, dq, d2q, tuple(boundaries), blends))
        problems.append(PathTimingProblem(s, q, dq, d2q, vmax, amax, 1.0))
    alone_index: dict[int, int] = {}
    for group in groups:
        for i in group:
            if i not in alone_index:
                t = tracks[i]
                dq = _slopes(t)
                d2q = np.gradient(dq, t.s, axis=0, edge_order=2) if t.s.size > 2 else np.zeros_like(dq)
                alone_index[i] = len(problems)
                problems.append(PathTimingProblem(t.s, t.joints, dq, d2q, vmax, amax, 1.0))
    timings = plan_path_timings(problems)
    chains = []
    for c, (group, s, q, dq, d2q, cuts, found) in enumerate(built):
        motion = ChainMotion(s, q, dq, d2q, timings[c])
        alone = tuple(timings[alone_index[i]] for i in group)
        saved = _savings(group, found, cuts, motion, alone, pieces, tracks, report, steps)
        chains.append(Chain(tuple(group), tuple(steps[i].instruction for i in group),
                            tuple(saved), motion, cuts,
                            tuple(t.duration for t in alone)))
    return tuple(chains)


def _savings(group: list[int], blends: list[Blend], boundaries: tuple[float, ...],
             motion: ChainMotion, alone: tuple[PathTiming, ...],
             pieces: dict[int, tuple[BlendPiece, int, int, float]], tracks: dict[int, Track],
             report: _Reporter, steps: Sequence[Step]) -> list[Blend]:
    """Each blend's saving: the time the two moves alone spend from the first cut to the corner
    and from the corner to the second cut, less the time the blend takes."""
    from dataclasses import replace

    out = []
    times = motion.time_at(np.asarray(boundaries))
    for k, blend in enumerate(blends):
        i, j = group[k], group[k + 1]
        _, ia, ib, _ = pieces[i]
        ta, tb = alone[k], alone[k + 1]
        t_a = ta.duration - float(np.interp(tracks[i].s[ia], ta.s, ta.times))
        t_b = float(np.interp(tracks[j].s[ib], tb.s, tb.times))
        blend_time = float(times[2 * k + 1] - times[2 * k])
        speed = None
        a_t, b_t = tracks[i], tracks[j]
        if a_t.cartesian and b_t.cartesian:
            s0, s1 = boundaries[2 * k], boundaries[2 * k + 1]
            inside = (motion.timing.s >= s0) & (motion.timing.s <= s1)
            piece = pieces[i][0]
            sd = motion.timing.s_dot[inside]
            along = np.interp(motion.timing.s[inside] - s0, piece.s, cast(np.ndarray, piece.speeds))
            speed = float(np.min(sd * along)) if sd.size else None
            want = min(a_t.speed, b_t.speed)
            if speed is not None and speed < SPEED_DIP * want:
                report.add("W057", Severity.WARNING, steps[i].instruction,
                           f"the tool slows to {speed * 1000:.0f} mm/s through this blend (the "
                           f"moves ask for {want * 1000:.0f} mm/s): the joints' acceleration "
                           "limits turn the corner no faster",
                           "speed dip in the blend",
                           help_text="a larger zone gives a gentler corner; or accept the dip")
        out.append(replace(blend, saved=t_a + t_b - blend_time, min_tool_speed=speed))
    return out
