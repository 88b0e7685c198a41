"""Motion checks before anything moves: every target reachable, inside limits, not degenerate.

Walks the flat IR in execution order with the joint state a controller would have (the program
starts at the robot's home pose), solving each target on the branch nearest the current joints,
exactly as the trajectory generator will. Problems come back as diagnostics at the target's
span, with the numbers and, where one exists, the fix.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from kinematics.arc import Arc
from kinematics.cartesian_path import PLAN_RESOLUTION, Resolution
from kinematics.failure import FailureKind  # this and elbow_and_axis: used per move, imported once
from kinematics.orientation import Orientation
from kinematics.robot import RobotModel
from kinematics.singularity import elbow_and_axis

from lang import ir
from lang.diagnostics import Diagnostic, Label, Severity
from lang.source import Span

from .follow import FollowedPath, PathStart, Pending, finish_pending, follow

# Orientation requests further than this from what 5 DOF reach are errors; closer ones are
# projected silently (a hand-typed yaw of atan2(y, x) rounded to 0.1 deg must pass).
ORIENTATION_TOLERANCE = math.radians(0.5)
ZERO_MOVE = 1e-9  # m and rad: moves shorter than this are zero-length
NEAR_SINGULAR_ELBOW = math.sin(math.radians(3.0))  # |sin q3| below this: elbow almost stretched
NEAR_SINGULAR_AXIS = 0.010  # m: tip this close to the base axis


@dataclass(frozen=True)
class CheckOptions:
    orientation_tolerance: float = ORIENTATION_TOLERANCE
    resolution: Resolution = PLAN_RESOLUTION  # path samples: the same grid the planner times
    paths: bool = True  # False: targets only (no path samples; the result cannot be planned)


@dataclass(frozen=True)
class Step:
    """One instruction as the arm will execute it: joints before and after, and for MOVES and
    MOVEC the followed path. `ok` is False when the instruction was reported as an error."""

    instruction: ir.Instruction
    start: tuple[float, ...]
    end: tuple[float, ...]
    speed: float  # the global SPEED fraction in force
    path: FollowedPath | None = None
    ok: bool = True


@dataclass(frozen=True)
class MotionResolution:
    steps: tuple[Step, ...]
    diagnostics: tuple[Diagnostic, ...]


@dataclass(frozen=True)
class ResolvedTarget:
    """A target solved to joints (what the trajectory generator starts from)."""

    joints: tuple[float, ...]
    pitch: float | None = None  # ACL pitch/roll used for Cartesian targets
    roll: float | None = None


def _mm(v: float) -> str:
    return f"{v * 1000:.1f}"


def _deg(v: float) -> str:
    return f"{math.degrees(v) + 0.0:.1f}".replace("-0.0", "0.0")


class _Walker:
    """Carries the joint state through the program and collects diagnostics."""

    def __init__(self, robot: RobotModel, options: CheckOptions):
        from kinematics import Arm

        self.arm = Arm.from_model(robot)
        self.robot = robot
        self.options = options
        self.joints: tuple[float, ...] = tuple(robot.home)
        self.diagnostics: list[Diagnostic] = []
        self._seen: set[tuple[str, Span, str]] = set()
        # After a move fails the arm's position is unknown: checks that compare with the
        # current position (zero-length moves, arcs from here) wait for the next known state.
        self.known = True
        # Paths whose jump test and residual are left for one batch at the end (`defer`): each
        # with where its W034 would have gone in `diagnostics`, and the move it belongs to.
        self.defer = True
        self.pending: list[tuple[FollowedPath, Pending, int, ir.MoveS | ir.MoveC]] = []
        self.pending_samples = 0
        # each finished path by the id of the placeholder the steps hold (kept alive with it)
        self.finished: dict[int, tuple[FollowedPath, FollowedPath]] = {}

    # -- reporting -------------------------------------------------------------------------

    def report(self, code: str, severity: Severity, message: str, span: Span, label: str,
               origin: ir.Origin, *, notes: tuple[str, ...] = (), help: str | None = None,
               fix: tuple[tuple[str, object], ...] = (), labels: tuple[Label, ...] = ()) -> None:
        key = (code, span, message)
        if key in self._seen:  # the same target in every loop pass: say it once
            return
        self._seen.add(key)
        secondary = labels + ((Label(origin.span, "in this command"),) if origin.span != span else ())
        self.diagnostics.append(Diagnostic(code, severity, message, Label(span, label), secondary,
                                           notes, help, fix, origin.chain))

    # -- solving -----------------------------------------------------------------------------

    def solve(self, target: ir.Target, origin: ir.Origin) -> ResolvedTarget | None:
        """Joints for a target from the current state, or None after reporting why not."""
        if isinstance(target, ir.JointTarget):
            return self._check_joint_target(target, origin)
        return self._solve_pose(target, origin)

    def _check_joint_target(self, target: ir.JointTarget, origin: ir.Origin) -> ResolvedTarget | None:
        from kinematics.failure import excess_degrees
        from kinematics.inverse import LIMIT_EPS

        ok = True
        joints = []
        for k, (value, joint) in enumerate(zip(target.joints, self.robot.joints)):
            # the IK's test: within LIMIT_EPS of a limit is on it (and clamped onto it)
            if joint.lower - LIMIT_EPS <= value <= joint.upper + LIMIT_EPS:
                joints.append(min(max(value, joint.lower), joint.upper))
                continue
            ok = False
            limit = joint.upper if value > joint.upper else joint.lower
            side = "upper" if value > joint.upper else "lower"
            shown = _deg(value) if _deg(value) != _deg(limit) else f"{math.degrees(value):.10g}"
            self.report("E023", Severity.ERROR,
                        f"joint {k + 1} ({joint.name}) {shown} deg is outside its limits "
                        f"[{_deg(joint.lower)}, {_deg(joint.upper)}] deg",
                        target.span, f"past the {side} limit by {excess_degrees(value - limit)} deg", origin,
                        help=f"the nearest allowed value is {_deg(limit)} deg",
                        fix=(("joint", k + 1), ("value_deg", round(math.degrees(limit), 3))))
        return ResolvedTarget(tuple(joints)) if ok else None

    def _solve_pose(self, target: ir.PoseTarget, origin: ir.Origin) -> ResolvedTarget | None:
        o = target.orientation
        if isinstance(o, ir.RPY):
            pose = self.arm.solve_rpy(target.position, o.roll, o.pitch, o.yaw, self.joints,
                                      self.options.orientation_tolerance)
            solution, pitch, roll = pose.solution, pose.pitch, pose.roll
            if not pose.ok and solution.failure is not None \
                    and solution.failure.kind is FailureKind.ORIENTATION:
                nearest = Orientation.from_acl(pitch, roll, math.atan2(target.position[1],
                                                                       target.position[0]))
                rpy_roll, rpy_pitch, yaw = nearest.as_rpy()
                self.report("E024", Severity.ERROR,
                            f"orientation not reachable with 5 DOF: {math.degrees(pose.residual):.2f} deg "
                            f"from the nearest reachable one",
                            target.span, "this orientation", origin,
                            notes=("a 5-DOF arm keeps its tool axis in the vertical plane through "
                                   "the base axis and the tip",),
                            help=f"the nearest reachable orientation is roll {_deg(rpy_roll)}, pitch "
                                 f"{_deg(rpy_pitch)}, yaw {_deg(yaw)} (ACL pitch {_deg(pitch)}, roll {_deg(roll)})",
                            fix=(("roll_deg", round(math.degrees(rpy_roll), 3)),
                                 ("pitch_deg", round(math.degrees(rpy_pitch), 3)),
                                 ("yaw_deg", round(math.degrees(yaw), 3))))
                return None
        else:
            pitch, roll = o.pitch, o.roll
            solution = self.arm.solve(target.position, pitch, roll, self.joints)
        if solution.ok:
            return ResolvedTarget(solution.joints, pitch, roll)
        failure = solution.failure
        assert failure is not None  # not ok: there is a reason
        if failure.kind is FailureKind.OUT_OF_REACH:
            self.report("E020", Severity.ERROR, f"target {failure.describe(self.robot)}",
                        target.span, "cannot be reached", origin, labels=_defined_at(target),
                        notes=(f"the wrist centre must lie within {_mm(self.robot.geometry.wrist_reach_max)} mm "
                               f"of the shoulder at this pitch",),
                        **self._nearest_reachable(target.position, pitch, roll))
        elif failure.kind is FailureKind.JOINT_LIMIT and failure.joint is not None:
            joint = self.robot.joints[failure.joint]
            self.report("E023", Severity.ERROR, f"target outside joint limits: {failure.describe(self.robot)}",
                        target.span, f"joint {failure.joint + 1} ({joint.name}) out of limits", origin,
                        notes=("no arm configuration (front or back, elbow up or down) reaches it "
                               "inside the limits",))
        else:
            self.report("E003", Severity.ERROR, "target has a coordinate that is not a finite number",
                        target.span, "not finite", origin)
        return None

    def _nearest_reachable(self, position: tuple[float, ...], pitch: float,
                           roll: float) -> dict[str, Any]:
        """Help with the nearest reachable point on the line to the shoulder, by bisection."""
        g = self.robot.geometry
        shoulder = (0.0, 0.0, g.d1)
        inside = None
        for fraction in (0.5, 0.25, 0.75, 0.1, 0.9):
            p = tuple(s + fraction * (t - s) for s, t in zip(shoulder, position))
            if self.arm.solve(p, pitch, roll, self.joints).ok:
                inside = fraction
                break
        if inside is None:
            return {"help": "move the target closer to the arm"}
        lo, hi = inside, 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            p = tuple(s + mid * (t - s) for s, t in zip(shoulder, position))
            lo, hi = (mid, hi) if self.arm.solve(p, pitch, roll, self.joints).ok else (lo, mid)
        lo -= 2e-4 / max(math.dist(shoulder, position), 1e-9)  # 0.2 mm inside: survives rounding
        point = tuple(s + lo * (t - s) for s, t in zip(shoulder, position))
        text = ", ".join(_mm(v) for v in point)
        return {"help": f"the nearest reachable point toward the shoulder at this pitch is ({text}) mm",
                "fix": (("position_mm", [round(v * 1000, 1) for v in point]),)}

    # -- per instruction ---------------------------------------------------------------------

    def lost(self) -> None:
        self.known = False

    def move_to(self, resolved: ResolvedTarget, target_span: Span, origin: ir.Origin,
                warn_zero: bool = True) -> None:
        if warn_zero and self.known and max(abs(a - b) for a, b in zip(resolved.joints, self.joints)) < ZERO_MOVE:
            self.report("W060", Severity.WARNING, "zero-length move: the arm is already there",
                        target_span, "same as the current position", origin,
                        help="remove this move, or check that the right position is used")
        self._warn_singular(resolved.joints, target_span, origin)
        self.joints = resolved.joints
        self.known = True

    def _warn_singular(self, joints: tuple[float, ...], span: Span, origin: ir.Origin) -> None:
        elbow, axis = elbow_and_axis(self.robot.geometry, joints)
        if elbow < NEAR_SINGULAR_ELBOW:
            self.report("W032", Severity.WARNING,
                        "target near a singularity: the elbow is almost fully stretched or folded",
                        span, f"elbow at {_deg(joints[2])} deg", origin,
                        notes=("near a singularity small tool motions need large joint motions",))
        elif axis < NEAR_SINGULAR_AXIS:
            self.report("W032", Severity.WARNING,
                        f"target near a singularity: the tip is {_mm(axis)} mm from the base axis",
                        span, "on the base axis the base angle is undetermined", origin)

    def tip(self) -> tuple[float, ...]:
        pose = self.arm.forward(self.joints)
        return tuple(float(v) for v in pose.positions[0])

    def check_arc(self, move: ir.MoveC) -> Arc | None:
        """Reject arcs whose three points do not define a circle the arm can follow."""
        from kinematics.arc import ArcProblem, arc_through

        start = self.tip()
        arc = arc_through(start, move.via.position, move.target.position)
        if isinstance(arc, ArcProblem):
            if arc.kind == "coincident":
                which = " and ".join(arc.points)
                on_via = "via" in arc.points
                primary = move.via if on_via else move.target
                self.report("E043", Severity.ERROR,
                            f"MOVEC points coincide: {which} are {_mm(arc.distance)} mm apart",
                            primary.span, f"same point as the {'start' if 'start' in arc.points else 'target'}",
                            move.origin,
                            help="a circle needs three distinct points: start, via and target")
            else:
                chord = max(math.dist(start, move.target.position), math.dist(start, move.via.position),
                            math.dist(move.via.position, move.target.position))
                self.report("E040", Severity.ERROR,
                            f"MOVEC points are colinear: the via point lies {arc.colinearity * chord * 1000:.4f} mm "
                            f"off the line through start and target",
                            move.via.span, "on the line from the start to the target", move.origin,
                            help="move the via point off the line, or use MOVES for a straight line")
            return None
        reach = self.robot.geometry.reach + self.robot.geometry.a1
        if arc.radius > reach:
            self.report("E041", Severity.ERROR,
                        f"MOVEC arc radius {_mm(arc.radius)} mm is beyond the arm's reach ({_mm(reach)} mm)",
                        move.via.span, "via point makes the circle too large", move.origin,
                        help="move the via point further from the line between start and target")
            return None
        if arc.sweep > math.radians(270):
            self.report("W042", Severity.WARNING,
                        f"MOVEC arc sweeps {math.degrees(arc.sweep):.0f} deg",
                        move.via.span, "via point", move.origin,
                        notes=("arcs this long are often a mistaken via point",),
                        help="check the via point, or split the arc into two MOVECs")
        return arc


def _defined_at(target: ir.PoseTarget) -> tuple[Label, ...]:
    """A label at the POS line that gave a named position its coordinates."""
    if target.defined is None or target.name is None or target.defined == target.span:
        return ()
    return (Label(target.defined, f"`{target.name}` defined here"),)


def resolve_motion(program: ir.Program, robot: RobotModel, options: CheckOptions | None = None) -> MotionResolution:
    """Walk the program as the controller will: joints before and after every instruction,
    paths for MOVES and MOVEC, and every problem found on the way, in program order.

    The paths' jump tests and orientation residuals, which change nothing of the walk unless a
    path jumps, run for all paths in one batch after it; if one does jump the walk is done
    again checking each path in turn (a jump is an error: such a program is not planned)."""
    resolution = _resolve(program, robot, options or CheckOptions(), defer=True)
    if resolution is None:
        resolution = _resolve(program, robot, options or CheckOptions(), defer=False)
    assert resolution is not None  # without deferring there is nothing to fall back from
    return resolution


def _resolve(program: ir.Program, robot: RobotModel, options: CheckOptions,
             defer: bool) -> MotionResolution | None:
    walker = _Walker(robot, options)
    walker.defer = defer
    steps = []
    speed = robot.default_speed_percent / 100.0
    # A move checked from the same joint state as before gives the same path and the same
    # diagnostics (which the walker reports once per span anyway): every pass of a REPEAT after
    # the first starts where the one before did, so each pass is solved once, not 20,000 times.
    seen: dict[tuple[Any, ...], tuple[FollowedPath | None, bool, tuple[float, ...], bool]] = {}
    for instruction in program.instructions:
        start = walker.joints
        path = None
        ok = True
        key = _replay_key(instruction, walker)
        if key is not None and key in seen:
            path, ok, walker.joints, walker.known = seen[key]
            steps.append(Step(instruction, start, walker.joints, speed, path, ok))
            continue
        if isinstance(instruction, ir.SetSpeed):
            speed = instruction.fraction
        elif isinstance(instruction, ir.Home):
            walker.move_to(ResolvedTarget(tuple(robot.home)), instruction.origin.span,
                           instruction.origin, warn_zero=False)
        elif isinstance(instruction, ir.MoveJ):
            resolved = walker.solve(instruction.target, instruction.origin)
            ok = resolved is not None
            if resolved is not None:
                walker.move_to(resolved, instruction.target.span, instruction.origin)
        elif isinstance(instruction, (ir.MoveS, ir.MoveC)):
            path = _follow_move(walker, instruction)
            ok = path is not None or not walker.options.paths
        if not ok:
            walker.lost()
        if key is not None:
            seen[key] = (path, ok, walker.joints, walker.known)
        steps.append(Step(instruction, start, walker.joints, speed, path, ok))
        if walker.pending_samples > PENDING_SAMPLES and not _finish_pending(walker):
            return None
    if walker.pending and not _finish_pending(walker):
        return None
    if walker.finished:
        for k, step in enumerate(steps):
            if step.path is not None and id(step.path) in walker.finished:
                steps[k] = dataclasses.replace(step, path=walker.finished[id(step.path)][1])
    return MotionResolution(tuple(steps), tuple(walker.diagnostics))


# path samples whose deferred checks may wait at a time: bounds the memory they hold
PENDING_SAMPLES = 50_000


def _finish_pending(walker: _Walker) -> bool:
    """Run the deferred path checks; keep each path with its residual for the steps, and put its
    W034 where checking the path in turn would have reported it. False if a path jumps (or a
    W034 would repeat a report made since): the walk must be done without deferring."""
    finished = finish_pending(walker.robot, [(path, pending) for path, pending, _, _ in walker.pending])
    if finished is None:
        return False
    inserts = []
    for (_, _, at, move), outcome in zip(walker.pending, finished):
        for found in outcome.findings:
            key = (found.code, move.target.span, found.message)
            if key in walker._seen:  # reported since the path was followed: order would differ
                return False
            walker._seen.add(key)  # as `report` does: later reports of the same text are silent
            secondary = (Label(move.origin.span, "in this command"),) if move.origin.span != move.target.span else ()
            inserts.append((at, Diagnostic(found.code, found.severity, found.message,
                                           Label(move.target.span, "target of this path"), secondary,
                                           found.notes, found.help, found.fix, move.origin.chain)))
    for at, diagnostic in reversed(inserts):  # stable: equal positions keep their order
        walker.diagnostics.insert(at, diagnostic)
    for (path, _, _, _), outcome in zip(walker.pending, finished):
        assert outcome.path is not None  # a path without a jump is followed
        walker.finished[id(path)] = (path, outcome.path)
    walker.pending, walker.pending_samples = [], 0
    return True


def _replay_key(instruction: ir.Instruction, walker: _Walker) -> tuple[Any, ...] | None:
    """What a move's check depends on: the move as written (not which loop pass or call led to
    it) and the walker's state. None for instructions that are cheap to check again."""
    kind = instruction.__class__
    if isinstance(instruction, (ir.MoveS, ir.MoveJ)):
        return kind, instruction.target, instruction.origin.span, walker.joints, walker.known
    if isinstance(instruction, ir.MoveC):
        return (kind, instruction.target, instruction.via, instruction.origin.span,
                walker.joints, walker.known)
    return None


def _follow_move(walker: _Walker, move: ir.MoveS | ir.MoveC) -> FollowedPath | None:
    """Check a MOVES or MOVEC: target, arc geometry, then the path; move the walker along it."""
    arc = None
    if isinstance(move, ir.MoveC):
        if walker.solve(move.via, move.origin) is None:
            return None
        if not walker.known:
            walker.solve(move.target, move.origin)
            return None
        arc = walker.check_arc(move)
        if arc is None:
            return None
    resolved = walker.solve(move.target, move.origin)
    if resolved is None or not walker.known:
        return None
    if not walker.options.paths:
        walker.move_to(resolved, move.target.span, move.origin, warn_zero=isinstance(move, ir.MoveS))
        return None
    assert resolved.pitch is not None and resolved.roll is not None  # a Cartesian target's
    outcome = follow(PathStart(walker.arm, walker.robot, walker.joints), move, arc, resolved.pitch,
                     resolved.roll, walker.options.resolution, resolved.joints, defer=walker.defer)
    if outcome.pending is not None and outcome.path is not None:
        walker.pending.append((outcome.path, outcome.pending, len(walker.diagnostics), move))
        walker.pending_samples += outcome.path.u.size
    for found in outcome.findings:
        walker.report(found.code, found.severity, found.message, move.target.span,
                      "target of this path", move.origin, notes=found.notes, help=found.help,
                      fix=found.fix)
    followed = outcome.path
    if followed is None:
        return None
    end = ResolvedTarget(tuple(float(v) for v in followed.joints[-1]), resolved.pitch, resolved.roll)
    walker.move_to(end, move.target.span, move.origin, warn_zero=isinstance(move, ir.MoveS))
    return followed


def check_motion(program: ir.Program, robot: RobotModel, options: CheckOptions | None = None) -> list[Diagnostic]:
    """Every problem with the program's targets, arcs and paths, in program order."""
    return list(resolve_motion(program, robot, options).diagnostics)
