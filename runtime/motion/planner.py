"""From the checked program to a timed plan: one motion per executed instruction.

Input is `runtime.motion.targets.resolve_motion`'s steps (joints before and after each instruction, the
followed path of every MOVES and MOVEC), so the plan moves exactly as the check walked. Each
segment starts and ends at rest and lasts a whole number of controller periods. Limits come
from the robot file, in one place: joint velocity (scaled by SPEED for joint moves) and
acceleration for every move, the Cartesian speed for MOVES and MOVEC. The planner aims a hair
inside them (`LIMIT_MARGIN`) so the sampled setpoints never exceed the real limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from kinematics.inverse import Solver
from kinematics.robot import RobotModel
from lang import ir
from lang.construct import dict_constructor
from lang.diagnostics import Diagnostic, Label, Severity
from lang.source import Span

from .blend import Blend, Chain, Window, plan_chains
from .follow import FollowedPath
from .gradients import path_derivatives
from .motions import (ROTATION_LENGTH, Array, Hold, JointMotion, Motion, PathMotion, at_ticks,
                      fit_to_ticks)
from .path_timing import PathTiming, PathTimingProblem, describe_limit, plan_path_timings
from .profiles import JointMoveProblem, Synchronization, plan_joint_move, plan_joint_moves
from .targets import Step


LIMIT_MARGIN = 0.995  # plan to 99.5 % of every limit; samples between grid points stay inside
SLOWED = 0.98  # a path whose top speed stays below this share of the request was slowed
ZERO_PATH = 1e-9  # m (or m-equivalent of rotation): shorter paths are zero-length moves
MAX_PROGRAM_SECONDS = 8 * 3600.0  # a work shift; longer programs (2.9 M setpoints at 100 Hz) are refused


@dataclass(frozen=True)
class PlanOptions:
    synchronization: Synchronization = "time"  # MOVEJ: "time" (time-optimal) or "phase" (straight in joints)


@dataclass(frozen=True, eq=False)
class Segment:
    index: int  # instruction index in the program
    instruction: ir.Instruction
    start_tick: int
    ticks: int
    motion: Motion | None  # None for instructions that take no time
    gripper_start: float  # opening, m
    gripper_end: float
    requested_speed: float | None = None  # m/s, MOVES/MOVEC
    reached_speed: float | None = None  # m/s, the path's top tool speed
    max_residual: float = 0.0  # rad, orientation projected along the path
    #: A blend between two moves (runtime.motion.blend): `instruction` is the move whose zone
    #: it flies by (its setpoints carry that line). None for every other segment.
    blend: Blend | None = None
    #: False where the segment hands over to a blend or from one to the next move while moving
    #: (a fly-by); True where the arm is at rest at its end (every FINE move: in-position waits).
    ends_at_rest: bool = True

    @property
    def end_tick(self) -> int:
        return self.start_tick + self.ticks

    @property
    def fine(self) -> bool:
        """A move that ends at rest at its target (FINE, or a zone that was not flown by): where
        the simulator and the controller wait until the arm is in position."""
        return (self.ticks > 0 and self.ends_at_rest and self.blend is None
                and isinstance(self.instruction, (ir.MoveJ, ir.MoveS, ir.MoveC, ir.Home)))


# The plan makes some of these for each of thousands of steps and paths: built without the
# frozen dataclasses' per-field object.__setattr__ (lang.construct; a segment 2.7 -> 0.7 us).
_new_segment = dict_constructor(Segment)
_new_problem = dict_constructor(PathTimingProblem)
_new_path_motion = dict_constructor(PathMotion)
_new_joint_motion = dict_constructor(JointMotion)


@dataclass(frozen=True)
class PlanSample:
    """The plan at some ticks: joints and their rates, gripper opening, instruction index."""

    tick: np.ndarray  # (n,) int64
    q: Array  # (n, dof) rad
    qd: Array  # (n, dof) rad/s
    qdd: Array  # (n, dof) rad/s²
    gripper: Array  # (n,) opening, m
    instruction: np.ndarray  # (n,) int: index into the program's instructions, -1 before any


@dataclass(frozen=True, eq=False)
class Plan:
    """A timed program, itself time-queryable: `at_ticks(k)` is setpoint k, `at(t)` any time."""

    robot: RobotModel
    segments: tuple[Segment, ...]
    period: float
    diagnostics: tuple[Diagnostic, ...] = field(default=())
    blends: tuple[Blend, ...] = field(default=())  # every blend, in time order

    @property
    def ticks(self) -> int:
        return self.segments[-1].end_tick if self.segments else 0

    @property
    def duration(self) -> float:
        return self.ticks * self.period

    def at_ticks(self, ticks: ArrayLike) -> PlanSample:
        """Setpoints at whole ticks (clamped to [0, ticks]); tick 0 is home at rest."""
        tick = np.clip(np.atleast_1d(np.asarray(ticks, dtype=np.int64)), 0, self.ticks)
        dof = self.robot.dof
        q = np.broadcast_to(np.asarray(self.robot.home, dtype=float), (tick.size, dof)).copy()
        qd, qdd = np.zeros_like(q), np.zeros_like(q)
        gripper = np.full(tick.size, float(self.robot.gripper.max_opening))
        instruction = np.full(tick.size, self.segments[0].index if self.segments else -1,
                              dtype=np.int64)
        timed = [s for s in self.segments if s.ticks > 0 and s.motion is not None]
        if timed:
            ends = np.array([s.end_tick for s in timed])
            which = np.minimum(np.searchsorted(ends, tick, side="left"), len(timed) - 1)
            for k, segment in enumerate(timed):
                rows = np.flatnonzero((which == k) & (tick > 0))
                if rows.size == 0 or segment.motion is None:
                    continue
                local = tick[rows] - segment.start_tick
                q[rows], qd[rows], qdd[rows] = at_ticks(segment.motion, local, self.period)
                fraction = local / segment.ticks
                gripper[rows] = segment.gripper_start + (segment.gripper_end
                                                         - segment.gripper_start) * fraction
                instruction[rows] = segment.index
        return PlanSample(tick, q, qd, qdd, gripper, instruction)

    def at(self, t: ArrayLike) -> PlanSample:
        """The plan at times t (s), on the tick grid (rounded down to a setpoint)."""
        times = np.atleast_1d(np.asarray(t, dtype=float))
        return self.at_ticks(np.floor(times / self.period + 1e-9).astype(np.int64))


def _speed_fraction(step: Step, override: ir.Speed | None) -> float:
    if override is not None and override.fraction is not None:
        return override.fraction
    return step.speed


def joint_motion(robot: RobotModel, start: Sequence[float], end: Sequence[float], fraction: float,
                 options: PlanOptions | None = None) -> JointMotion:
    """A joint move (MOVEJ, HOME, the controller's `home`) at `fraction` of the joint speeds."""
    options = options or PlanOptions()
    problem = JointMoveProblem(
        start=tuple(start), goal=tuple(end),
        max_velocity=tuple(v * fraction * LIMIT_MARGIN for v in robot.max_speeds),
        max_acceleration=tuple(a * LIMIT_MARGIN for a in robot.max_accels),
        synchronization=options.synchronization)
    return JointMotion(plan_joint_move(problem))


def _joint_motions(robot: RobotModel, steps: Sequence[Step], indices: list[int],
                   options: PlanOptions) -> dict[int, JointMotion]:
    """`joint_motion` of the MOVEJ and HOME steps at `indices`, all planned in one batch
    (`profiles.plan_joint_moves`: the same moves, with numpy over the moves)."""
    if not indices:
        return {}
    fractions, starts, ends = [], [], []
    for i in indices:  # each move's `_speed_fraction` and its ends, in one pass
        step = steps[i]
        instruction = step.instruction
        assert isinstance(instruction, (ir.MoveJ, ir.Home))
        override = instruction.speed
        fractions.append(override.fraction if override is not None and override.fraction is not None
                         else step.speed)
        starts.append(step.start)
        ends.append(step.end)
    # v * fraction * LIMIT_MARGIN per joint, as `joint_motion` multiplies
    vmax = np.array(robot.max_speeds) * np.array(fractions)[:, None] * LIMIT_MARGIN
    amax = np.array([a * LIMIT_MARGIN for a in robot.max_accels])
    moves = plan_joint_moves(starts, ends, vmax, amax, options.synchronization)
    out = {}
    for i, move in zip(indices, moves):
        out[i] = _new_joint_motion(move)
    return out


class _JointMotionsAhead:
    """The MOVEJ/HOME motions of `indices` (in program order), planned JOINT_GROUP at a time as
    the plan reaches them (`take(i)`, in that order): a program cut off by E053 plans its moves
    up to the cut, and at most one group more."""

    def __init__(self, robot: RobotModel, steps: Sequence[Step], indices: list[int], options: PlanOptions):
        self._robot, self._steps, self._indices, self._options = robot, steps, indices, options
        self._next = 0
        self._ready: dict[int, JointMotion] = {}

    def take(self, index: int) -> JointMotion:
        if index not in self._ready:
            group = self._indices[self._next:self._next + JOINT_GROUP]
            self._next += len(group)
            self._ready = _joint_motions(self._robot, self._steps, group, self._options)
        return self._ready.pop(index)


JOINT_GROUP = 1024  # joint moves planned in one batch


@dataclass(frozen=True, eq=False)
class _PathWork:
    """A MOVES/MOVEC path's timing problem, kept until all paths are timed together."""

    followed: FollowedPath
    scale: float
    s: np.ndarray
    dq: np.ndarray
    d2q: np.ndarray
    problem: PathTimingProblem


_new_path_work = dict_constructor(_PathWork)


def _path_scale(length: float, angle: float) -> float | None:
    """The path parameter's length scale, or None for a zero-length move (nothing to time);
    `length` and `angle` are the path's `length` and turn, `angle` (see `_path_angles`)."""
    scale = max(length, ROTATION_LENGTH * angle)
    return None if scale < ZERO_PATH else scale


def _path_angles(paths: Sequence[FollowedPath]) -> list[float]:
    """`path.angle` of every path (the turn from its start frame to its end frame) in one
    numpy step: `rotation_angles` sums the same products in the same order for one matrix
    pair or many, so these are the same floats."""
    from kinematics.orientation import rotation_angles

    if not paths:
        return []
    starts = np.array([f.path.start_rotation for f in paths])
    ends = np.array([f.path.end_rotation for f in paths])
    angles: list[float] = rotation_angles(starts, ends).tolist()
    return angles


def _path_work(followed: FollowedPath, length: float, tool_speed: float, scale: float,
               s: np.ndarray, dq: np.ndarray, d2q: np.ndarray, max_velocity: np.ndarray,
               max_acceleration: np.ndarray) -> _PathWork:
    """The path's timing problem, from its grid s and dq/ds, d²q/ds² along it; `length` is
    `followed.path.length`, the limits the robot's joint limits times LIMIT_MARGIN."""
    cap = tool_speed * scale / length if length > 0 else 1e6
    problem = _new_problem(s=s, q=followed.joints, dq_ds=dq, d2q_ds2=d2q,
                      max_velocity=max_velocity, max_acceleration=max_acceleration,
                      max_path_speed=cap, max_path_accel=None)
    return _new_path_work(followed=followed, scale=scale, s=s, dq=dq, d2q=d2q, problem=problem)


def _path_motion(work: _PathWork, timing: PathTiming, solver: Solver) -> PathMotion:
    f = work.followed
    return _new_path_motion(path=f.path, s=work.s, scale=work.scale, joints=f.joints, pitch=f.pitch,
                   roll=f.roll, dq_ds=work.dq, d2q_ds2=work.d2q, branch=f.branch, timing=timing,
                   solver=solver)


def _requested_speed(step: Step, robot: RobotModel) -> float:
    """The tool speed a MOVES/MOVEC asks for, m/s: its own, or SPEED percent of the maximum."""
    instruction = step.instruction
    assert isinstance(instruction, (ir.MoveS, ir.MoveC))
    override = instruction.speed
    if override is not None and override.linear is not None:
        return override.linear
    return _speed_fraction(step, override) * robot.max_cartesian_speed


@dataclass(frozen=True, eq=False)
class _TimedPath:
    """A timed MOVES/MOVEC path and what its segments and W033 need of it, found once however
    many steps (loop passes) run it."""

    motion: PathMotion
    length: float  # m, `motion.path.length`
    reached: float  # m/s, the tool tip's top linear speed along the path
    code: int  # limit code where the path speed is highest (its first such grid point)
    where: float  # percent of the path there (on the timing's, refined, grid): W033's label


_new_timed_path = dict_constructor(_TimedPath)


def _time_paths(steps: Sequence[Step], robot: RobotModel, solver: Solver, speeds: dict[int, float],
                skip: frozenset[int] = frozenset()) -> dict[int, _TimedPath | None]:
    """Every MOVES/MOVEC path of the program timed in one batch (step index -> timed path, None
    for a zero-length move), but those in `skip` (moves joined by blends, timed with their
    chain); `speeds` are the steps' requested tool speeds."""
    # A path checked once for many loop passes (runtime.motion.targets replays it) is timed once too.
    first: dict[tuple[int, float], int] = {}
    same = {i: first.setdefault((id(steps[i].path), speed), i) for i, speed in speeds.items()
            if i not in skip}
    firsts = list(set(same.values()))
    followed = {i: _path(steps[i]) for i in firsts}
    lengths = {i: followed[i].path.length for i in firsts}
    angles = _path_angles([followed[i] for i in firsts])
    scales = {i: _path_scale(lengths[i], angle) for i, angle in zip(firsts, angles)}
    timed = [(i, scale) for i, scale in scales.items() if scale is not None]
    grids = _grids([followed[i].u for i, _ in timed], [scale for _, scale in timed])
    dq, d2q = path_derivatives([followed[i].joints for i, _ in timed], grids)
    vmax = np.array(robot.max_speeds) * LIMIT_MARGIN
    amax = np.array(robot.max_accels) * LIMIT_MARGIN
    work = [_path_work(followed[i], lengths[i], speeds[i], scale, grids[k], dq[k], d2q[k], vmax, amax)
            for k, (i, scale) in enumerate(timed)]
    timings = plan_path_timings([w.problem for w in work])
    out: dict[int, _TimedPath | None] = {i: None for i in scales}
    for first_k in range(0, len(timings), TOP_SPEED_GROUP):
        # the top path speed of a group of timings and its first grid point, in a few numpy steps
        group = range(first_k, min(first_k + TOP_SPEED_GROUP, len(timings)))
        sizes = np.array([timings[k].s_dot.size for k in group])
        starts = np.cumsum(sizes) - sizes
        s_dot = np.concatenate([timings[k].s_dot for k in group])
        top = np.maximum.reduceat(s_dot, starts)
        at_top = np.where(s_dot == np.repeat(top, sizes), np.arange(s_dot.size), s_dot.size)
        peaks = (np.minimum.reduceat(at_top, starts) - starts).tolist()
        for k, top_speed, peak in zip(group, top.tolist(), peaks):
            (i, scale), w, timing = timed[k], work[k], timings[k]
            motion = _path_motion(w, timing, solver)
            reached = top_speed * lengths[i] / scale
            where = float(timing.s[peak] / scale * 100)
            out[i] = _new_timed_path(motion=motion, length=lengths[i], reached=reached,
                             code=int(timing.limiting[peak]), where=where)
    return {i: out[j] for i, j in same.items()}


TOP_SPEED_GROUP = 256  # timings whose top speeds are found in one set of numpy steps


def _grids(us: list[np.ndarray], scales: list[float]) -> list[np.ndarray]:
    """`u * scale` of every path, as views of one product (the same elementwise multiplication
    in one numpy step instead of one per path)."""
    if not us:
        return []
    counts = [u.size for u in us]
    product = np.concatenate(us) * np.repeat(np.array(scales), counts)
    bounds = np.cumsum([0] + counts).tolist()
    return [product[b0:b1] for b0, b1 in zip(bounds, bounds[1:])]


def _path(step: Step) -> FollowedPath:
    assert step.path is not None  # a checked MOVES/MOVEC has its path
    return step.path


def _w033(segment: Segment, code: int, where: float, robot: RobotModel) -> Diagnostic | None:
    """W033 for a move whose top speed `segment.reached_speed` was capped by limit `code` at
    `where` percent of its path (None when that is not a joint velocity limit)."""
    reached, requested = segment.reached_speed, segment.requested_speed
    assert reached is not None and requested is not None
    if code <= 0 or code > robot.dof:  # acceleration-bound: a short move, not a slowed one
        return None
    instruction = segment.instruction
    assert isinstance(instruction, (ir.MoveS, ir.MoveC))
    # Both offers rounded down, so each gives at most what the joints allow (17 % of 600 mm/s
    # is 102 mm/s: the percentage is offered with the speed it gives).
    allowed = math.floor(reached * 1000)
    percent = math.floor(allowed / (robot.max_cartesian_speed * 1000) * 1000) / 10
    joint = robot.joints[code - 1]
    help_text = (f"the joints allow {allowed} mm/s on this path: ask for that "
                 f"(`SPEED {allowed} mm/s` on the move, or SPEED {percent:g}, which is "
                 f"{round(percent * robot.max_cartesian_speed * 10, 1):g} mm/s) to get a steady "
                 "speed") if percent >= 1 else None
    return Diagnostic(
        "W033", Severity.WARNING,
        f"path slowed to {allowed} mm/s of the requested "
        f"{requested * 1000:.0f} mm/s by joint {code} ({joint.name})'s velocity limit",
        Label(instruction.target.span, f"top speed at {where:.0f}% of the path"),
        (Label(instruction.origin.span, "in this command"),),
        (f"limited by the {describe_limit(code, robot.dof)} "
         f"({math.degrees(joint.max_speed):.1f} deg/s)",),
        help_text, (("speed_mm_s", round(reached * 1000, 1)),), instruction.origin.chain)


def build_plan(program: ir.Program, steps: Sequence[Step], robot: RobotModel,
               options: PlanOptions | None = None) -> Plan:
    """Time every step; `steps` must come from a resolution without errors.

    Moves joined by fly-by zones are timed together (runtime.motion.blend): each becomes a
    shortened move segment, with a blend segment between it and the next."""
    from kinematics import Solver

    options = options or PlanOptions()
    solver = Solver.from_model(robot)
    period = robot.controller_period
    gripper = robot.gripper.max_opening  # programs start with the gripper open
    tick = 0
    segments: list[Segment] = []
    slowed_at: dict[Span, list[Any]] = {}  # span -> [its first W033, count]: a line run many times is reported once
    speeds: dict[int, float] = {}
    joint_steps: list[int] = []  # MOVEJ and HOME
    for i, step in enumerate(steps):  # one pass over the steps for what the plan needs first
        if not step.ok:
            raise ValueError("a step failed its check; plan only checked programs")
        kind = type(step.instruction)
        if kind is ir.MoveS or kind is ir.MoveC:
            speeds[i] = _requested_speed(step, robot)
        elif kind is ir.MoveJ or kind is ir.Home:
            joint_steps.append(i)
    chained = plan_chains(steps, robot, speeds)
    if any(d.is_error for d in chained.diagnostics):
        return Plan(robot, (), period, chained.diagnostics)
    members = {i: (chain, k) for chain in chained.chains for k, i in enumerate(chain.steps)}
    cuts = {id(chain): _chain_ticks(chain, period) for chain in chained.chains}
    blends: list[Blend] = []
    paths = _time_paths(steps, robot, solver, speeds, skip=frozenset(members))
    joints = _JointMotionsAhead(robot, steps, [i for i in joint_steps if i not in members], options)
    fitted: dict[int, tuple[Motion, int]] = {}  # id(path motion) -> on ticks, for each step that runs it
    for index, step in enumerate(steps):
        instruction = step.instruction
        if index in members:
            chain, k = members[index]
            residual = step.path.max_residual if step.path is not None else 0.0
            made = _chain_segments(chain, k, cuts[id(chain)], tick, gripper, speeds, residual,
                                   period)
            slowed = _slowed_in_chain(made[0], chain, k, robot)
            if slowed is not None:
                _count_w033(slowed_at, slowed.primary.span, lambda: slowed)
            segments.extend(made)
            blends.extend(m.blend for m in made if m.blend is not None)
            tick = made[-1].end_tick
            if tick * period > MAX_PROGRAM_SECONDS:
                return Plan(robot, tuple(segments), period, (_too_long(instruction, tick * period),))
            continue
        requested = reached = None
        residual = 0.0
        grip_end = gripper
        motion: Motion | None = None
        timed: _TimedPath | None = None
        if isinstance(instruction, (ir.MoveJ, ir.Home)):
            motion = joints.take(index)
        elif isinstance(instruction, (ir.MoveS, ir.MoveC)):
            requested = speeds[index]
            timed = paths[index]
            if timed is not None:
                motion = timed.motion
                reached = timed.reached
                residual = step.path.max_residual if step.path else 0.0
        elif isinstance(instruction, ir.Delay):
            motion = Hold(np.array(step.start), instruction.seconds)
        elif isinstance(instruction, ir.WaitInput):  # SetOutput takes no time
            motion = Hold(np.array(step.start), instruction.seconds)
        elif isinstance(instruction, ir.Grip):
            grip_end = 0.0 if instruction.close else robot.gripper.max_opening
            seconds = robot.gripper.close_time if instruction.close else robot.gripper.open_time
            motion = Hold(np.array(step.start), seconds)
        ticks = 0
        if timed is not None:
            key = id(timed)
            if key not in fitted:
                fitted[key] = fit_to_ticks(timed.motion, period)
            motion, ticks = fitted[key]
        elif motion is not None:
            motion, ticks = fit_to_ticks(motion, period)
        segment = _new_segment(index, instruction, tick, ticks, motion if ticks else None, gripper,
                          grip_end, requested, reached, residual)
        if timed is not None and requested is not None and timed.length >= ZERO_PATH \
                and reached is not None and reached < SLOWED * requested \
                and 0 < timed.code <= robot.dof:  # W033: a joint velocity limit, not the request, capped it
            assert isinstance(instruction, (ir.MoveS, ir.MoveC))
            _count_w033(slowed_at, instruction.target.span,
                        lambda: _w033(segment, timed.code, timed.where, robot))
        segments.append(segment)
        tick += ticks
        gripper = grip_end
        if tick * period > MAX_PROGRAM_SECONDS:
            return Plan(robot, tuple(segments), period, (_too_long(instruction, tick * period),))
    return Plan(robot, tuple(segments), period,
                tuple(_once_per_line(slowed_at)) + chained.diagnostics, tuple(blends))


def _count_w033(slowed_at: dict[Span, list[Any]], span: Span,
                make: Callable[[], Diagnostic | None]) -> None:
    """One more execution of a line slowed by a joint velocity limit: its first W033 is built
    (`make()`), the others are counted (`_once_per_line` words them as a note)."""
    found = slowed_at.get(span)
    if found is None:
        diagnostic = make()
        if diagnostic is not None:
            slowed_at[span] = [diagnostic, 1]
    else:
        found[1] += 1


def _slowed_in_chain(segment: Segment, chain: Chain, k: int, robot: RobotModel) -> Diagnostic | None:
    """W033 for a MOVES/MOVEC of a chain whose top speed a joint velocity limit capped, as for a
    move on its own (the blends are left out: a corner may slow the tool, W057 says so)."""
    if segment.requested_speed is None or segment.reached_speed is None \
            or segment.reached_speed >= SLOWED * segment.requested_speed:
        return None
    s0 = chain.boundaries[2 * k - 1] if k else 0.0
    s1 = chain.boundaries[2 * k]
    timing = chain.motion.timing
    inside = np.flatnonzero((timing.s >= s0) & (timing.s <= s1))
    if inside.size == 0 or s1 <= s0:
        return None
    peak = int(inside[np.argmax(timing.s_dot[inside])])
    where = float((timing.s[peak] - s0) / (s1 - s0) * 100)  # of the part of the move flown
    return _w033(segment, int(timing.limiting[peak]), where, robot)


def _chain_ticks(chain: Chain, period: float) -> tuple[Motion, list[int]]:
    """The chain's motion on whole ticks, and the tick that ends each of its parts (moves and
    blends alternately)."""
    motion, ticks = fit_to_ticks(chain.motion, period)
    scale = ticks * period / chain.motion.duration if chain.motion.duration > 0 else 0.0
    times = chain.motion.time_at(np.asarray(chain.boundaries)) * scale
    # a move hands over at the first tick inside its blend, a blend at the last tick inside
    # it: every setpoint of a blend segment lies on the blend (within its zone)
    ends = [min(ticks, math.ceil(t / period - 1e-9) if k % 2 == 0 else math.floor(t / period + 1e-9))
            for k, t in enumerate(times)]
    ends[-1] = ticks
    for k in range(1, len(ends)):
        ends[k] = max(ends[k], ends[k - 1])
    return motion, ends


def _chain_segments(chain: Chain, k: int, cut: tuple[Motion, list[int]], tick: int,
                    gripper: float, speeds: dict[int, float], residual: float,
                    period: float) -> list[Segment]:
    """Move k of the chain (shortened) and the blend after it, unless it is the last; `tick` is
    where the move begins. Each is a `Window` of the chain's one motion on the tick grid."""
    motion, ends = cut
    begin = ends[2 * k - 1] if k else 0
    origin = tick - begin  # the chain's first tick
    parts: list[tuple[int, int, Blend | None]] = [(begin, ends[2 * k], None)]
    if k < len(chain.blends):
        parts.append((ends[2 * k], ends[2 * k + 1], chain.blends[k]))
    index = chain.steps[k]
    instruction = chain.instructions[k]
    last = k == len(chain.steps) - 1
    out = []
    for start, end, blend in parts:
        ticks = end - start
        window = Window(motion, start * period, ticks * period) if ticks else None
        requested = reached = None
        if blend is not None:
            blend = replace(blend, start_tick=origin + start, end_tick=origin + end)
        elif index in speeds:
            requested = speeds[index]
            s0 = chain.boundaries[2 * k - 1] if k else 0.0
            timing = chain.motion.timing
            inside = (timing.s >= s0) & (timing.s <= chain.boundaries[2 * k])
            reached = float(np.max(timing.s_dot[inside])) * requested if inside.any() else 0.0
        out.append(_new_segment(index, instruction, origin + start, ticks, window, gripper, gripper,
                           requested, reached, residual if blend is None else 0.0, blend,
                           ends_at_rest=last and blend is None))
    return out


def _too_long(instruction: ir.Instruction, seconds: float) -> Diagnostic:
    """E053: a program whose setpoints would not fit in memory or on a disk is refused."""
    return Diagnostic(
        "E053", Severity.ERROR,
        f"the program runs longer than {MAX_PROGRAM_SECONDS / 3600:.0f} hours "
        f"(at least {seconds / 3600:.1f} h by this command)",
        Label(instruction.origin.span, "the limit is passed here"), (),
        ("a DELAY, a very low speed or a loop count makes the program this long",),
        "check DELAY times, SPEED values (mm/s vs %) and REPEAT counts", (), instruction.origin.chain)


def _once_per_line(by_span: dict[Span, list[Any]]) -> list[Diagnostic]:
    out = []
    for first, count in by_span.values():
        if count > 1:
            first = replace(first, notes=first.notes + (
                f"slowed the same way in {count - 1} more execution(s) of this line",))
        out.append(first)
    return out
