"""Motion checks before anything moves: every target reachable, inside limits, not degenerate.

Walks the flat IR in execution order with the joint state a controller would have (the program
starts at the robot's home pose), solving each target on the branch nearest the current joints,
exactly as the trajectory generator will. Problems come back as diagnostics at the target's
span, with the numbers and, where one exists, the fix.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from dataclasses import dataclass
from typing import Any, NamedTuple

from kinematics.arc import Arc
from kinematics.cartesian_path import PLAN_RESOLUTION, Resolution
from kinematics.failure import FailureKind  # this and elbow_and_axis: used per move, imported once
from kinematics.orientation import Orientation
from kinematics.robot import RobotModel
from kinematics.singularity import elbow_and_axis

from lang import ir
from lang.diagnostics import Diagnostic, Label, Severity
from lang.source import Span

from .follow import Followed, FollowedPath, PathRequest, PathStart, follow, follow_many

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
        # Batching: a MOVES is not followed when walked; its path is left for one batch after
        # the walk (`requests`, each with where its W034 would have gone in `diagnostics`), and
        # the walk goes on from its solved target, which the path's last joints equal to a
        # rounding error: `source` is then the path whose exact end the joints stand for. What
        # the walk decides on such joints (`assumed`) is decided again on the exact ones after
        # the batch. Not batching: each path is followed in turn, or taken from `followed`
        # (outcomes of a batch, by move, exact start joints and solved target).
        self.batch = True
        self.source: PathRequest | None = None
        self.requests: list[tuple[PathRequest, int]] = []
        self.depth: dict[int, int] = {}  # by id of a request: how many paths its start waits for
        self.met: dict[tuple[Any, ...], PathRequest] = {}  # a path move met from stand-in joints: their source
        self.looping: set[tuple[Any, ...]] = set()  # ... and met again down the same chain
        self.outcomes: dict[int, Followed] = {}  # by id of the request
        self.path_ends: dict[int, tuple[float, ...] | None] = {}  # ... its path's last joints (`exact`)
        self.assumed: list[_Assumed] = []
        self.speculation_failed = False  # a decision on standing-in joints that cannot be checked again
        self.followed: dict[tuple[int, tuple[float, ...], tuple[float, ...] | None], Followed] = {}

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
        if self.source is not None:  # seeded with joints standing for a path's end
            _, solution, pitch, roll = self._pose_ik(target, self.joints)
            if solution.ok:
                resolved = ResolvedTarget(solution.joints, pitch, roll)
                self.assumed.append(_Assumed(self.joints, self.source, self.joints, None, target=target,
                                             resolved=resolved))
                return resolved
            if not self.settle():  # a target that fails is reported from the exact joints
                self.speculation_failed = True
                return None
        return self._solve_pose(target, origin)

    def _pose_ik(self, target: ir.PoseTarget, seed: tuple[float, ...]) -> tuple[Any, Any, float, float]:
        """The IK of a Cartesian target from `seed`: (the RPY pose or None, solution, pitch, roll)."""
        o = target.orientation
        if isinstance(o, ir.RPY):
            pose = self.arm.solve_rpy(target.position, o.roll, o.pitch, o.yaw, seed,
                                      self.options.orientation_tolerance)
            return pose, pose.solution, pose.pitch, pose.roll
        return None, self.arm.solve(target.position, o.pitch, o.roll, seed), o.pitch, o.roll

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
        pose, solution, pitch, roll = self._pose_ik(target, self.joints)
        if pose is not None:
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
                warn_zero: bool = True, end_source: PathRequest | None = None) -> None:
        """Go to `resolved`: to the end of the path `end_source` (batching), whose exact joints
        the solved target stands for until the batch."""
        if self.source is not None or end_source is not None:
            self.assumed.append(_Assumed(self.joints, self.source, resolved.joints, end_source,
                                         warn_zero=warn_zero, known=self.known))
        if warn_zero and self.known and _zero_move(self.joints, resolved.joints):
            self.report("W060", Severity.WARNING, "zero-length move: the arm is already there",
                        target_span, "same as the current position", origin,
                        help="remove this move, or check that the right position is used")
        singular = self.singular(resolved.joints)
        if singular is not None:
            self.report("W032", Severity.WARNING, singular[0], target_span, singular[1], origin,
                        notes=singular[2])
        self.joints = resolved.joints
        self.known = True
        self.source = end_source

    def singular(self, joints: tuple[float, ...]) -> tuple[str, str, tuple[str, ...]] | None:
        """W032's message, label and notes for a target at `joints`, if near a singularity."""
        elbow, axis = elbow_and_axis(self.robot.geometry, joints)
        if elbow < NEAR_SINGULAR_ELBOW:
            return ("target near a singularity: the elbow is almost fully stretched or folded",
                    f"elbow at {_deg(joints[2])} deg",
                    ("near a singularity small tool motions need large joint motions",))
        if axis < NEAR_SINGULAR_AXIS:
            return (f"target near a singularity: the tip is {_mm(axis)} mm from the base axis",
                    "on the base axis the base angle is undetermined", ())
        return None

    # -- batching ------------------------------------------------------------------------------

    def exact(self, joints: tuple[float, ...], source: PathRequest | None) -> tuple[float, ...] | None:
        """The exact joints that `joints` stand for: the end of `source`'s path, once followed
        (None if it cannot be followed)."""
        if source is None:
            return joints
        end = self.path_ends.get(id(source), _UNSEEN)
        if end is _UNSEEN:
            outcome = self.outcomes[id(source)]
            end = self.path_ends[id(source)] = \
                None if outcome.path is None else tuple(outcome.path.joints[-1].tolist())
        return end

    def loops_back(self, key: tuple[Any, ...]) -> bool:
        """Whether the move of `key` was met from the same stand-in joints before, with a source
        on the chain of paths that leads to the current one (checked up to LOOP_SEARCH back)."""
        assert self.source is not None
        before = self.met.get(key)
        self.met[key] = self.source
        if before is None or before is self.source:  # new, or the same state again (replayed)
            return False
        request: PathRequest | None = self.source.after
        for _ in range(LOOP_SEARCH):
            if request is None or id(request) in self.outcomes:
                return False
            if request is before:
                return True
            request = request.after
        return True  # a chain this long: follow it now either way

    def settle(self) -> bool:
        """Follow now the paths whose end the joints stand for (a MOVEC's arc starts at the
        exact tip); False if one cannot be followed."""
        chain = []
        request = self.source
        while request is not None and id(request) not in self.outcomes:
            chain.append(request)
            request = request.after
        for request in reversed(chain):
            if not self._follow_batch([request]):
                return False
        exact = self.exact(self.joints, self.source)
        if exact is None:
            return False
        self.joints, self.source = exact, None
        return True

    def _follow_batch(self, requests: list[PathRequest]) -> bool:
        """Follow paths whose start paths are followed; False if a start path cannot be."""
        starts = []
        for r in requests:
            start = self.exact(r.start, r.after)
            if start is None:
                return False
            starts.append(start)
        exact = [dataclasses.replace(r, start=start, after=None) for r, start in zip(requests, starts)]
        outcomes = follow_many(self.arm, self.robot, exact, self.options.resolution)
        for request, start, outcome in zip(requests, starts, outcomes):
            self.outcomes[id(request)] = outcome
            self.followed[(id(request.move), start, request.end_joints)] = outcome
        return True

    def holds(self, assumed: "_Assumed") -> bool:
        """Whether a decision taken on joints standing for a path's end is the same on the exact ones."""
        start, end = self.exact(assumed.start, assumed.start_source), self.exact(assumed.end, assumed.end_source)
        if start is None or end is None:
            return False
        if assumed.target is not None:  # a target solved from the start
            if start == assumed.start:
                return True
            _, solution, pitch, roll = self._pose_ik(assumed.target, start)
            resolved = assumed.resolved
            return (solution.ok and resolved is not None
                    and (solution.joints, pitch, roll) == (resolved.joints, resolved.pitch, resolved.roll))
        if (start, end) == (assumed.start, assumed.end):
            return True
        zero = assumed.warn_zero and assumed.known
        return (zero and _zero_move(start, end)) == (zero and _zero_move(assumed.start, assumed.end)) \
            and self.singular(end) == self.singular(assumed.end)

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


_UNSEEN: Any = object()  # `exact`: not looked up yet (None: the path cannot be followed)
LOOP_SEARCH = 64  # paths down a chain that `_Walker.loops_back` looks through


def _zero_move(start: tuple[float, ...], end: tuple[float, ...]) -> bool:
    return bool(max(map(abs, map(operator.sub, end, start))) < ZERO_MOVE)


class _Assumed(NamedTuple):
    """A decision the walk took on joints that stand for the end of a path not yet followed:
    a target solved from them (`target`, with what it gave), or a move's warnings. (A named
    tuple: the walk makes one per move after a path, and a tuple is the cheapest record.)"""

    start: tuple[float, ...]
    start_source: PathRequest | None
    end: tuple[float, ...]
    end_source: PathRequest | None
    warn_zero: bool = False
    known: bool = True
    target: ir.PoseTarget | None = None
    resolved: ResolvedTarget | None = None


def _defined_at(target: ir.PoseTarget) -> tuple[Label, ...]:
    """A label at the POS line that gave a named position its coordinates."""
    if target.defined is None or target.name is None or target.defined == target.span:
        return ()
    return (Label(target.defined, f"`{target.name}` defined here"),)


def resolve_motion(program: ir.Program, robot: RobotModel, options: CheckOptions | None = None) -> MotionResolution:
    """Walk the program as the controller will: joints before and after every instruction,
    paths for MOVES and MOVEC, and every problem found on the way, in program order.

    The paths are followed in batches after the walk (`follow_many`, one per depth of a chain
    of paths, each starting where the one before ends), the walk going on from each path's
    solved target meanwhile; what it decided on those joints is decided again on the exact
    ones. Where that differs, or a path cannot be followed (an error), the walk is done again
    following each path in turn, taking the batch's outcome wherever a path starts from the
    same joints: the result is the same either way."""
    options = options or CheckOptions()
    walker = _Walker(robot, options)
    resolution = _resolve(program, walker)
    if resolution is None:
        again = _Walker(robot, options)
        again.batch, again.followed = False, walker.followed
        resolution = _resolve(program, again)
    assert resolution is not None  # without batching there is nothing to fall back from
    return resolution


def _resolve(program: ir.Program, walker: _Walker) -> MotionResolution | None:
    robot = walker.robot
    steps = []
    sources: list[tuple[PathRequest | None, PathRequest | None]] = []  # batching: what start, end stand for
    speed = robot.default_speed_percent / 100.0
    # A move checked from the same joint state as before gives the same path and the same
    # diagnostics (which the walker reports once per span anyway): every pass of a REPEAT after
    # the first starts where the one before did, so each pass is solved once, not 20,000 times.
    seen: dict[tuple[Any, ...], tuple[Any, bool, tuple[float, ...], bool, PathRequest | None]] = {}
    for instruction in program.instructions:
        start, start_source = walker.joints, walker.source
        path: Any = None  # FollowedPath, or while batching its PathRequest
        ok = True
        key = _replay_key(instruction, walker)
        if key is not None and walker.source is not None and instruction.__class__ is not ir.MoveJ:
            # a path met again from the same stand-in joints, down the chain of paths that led to
            # it the first time (a loop's next pass): make them exact first, so the passes replay
            # as they do followed in turn, instead of each pass adding to the chain
            if key in walker.looping or walker.loops_back(key):
                walker.looping.add(key)  # and every later pass too, until the passes replay
                if not walker.settle():
                    return None
                start, start_source = walker.joints, walker.source
                key = _replay_key(instruction, walker)
        if key is not None:
            key += (None if walker.source is None else id(walker.source),)  # (alive in walker.requests)
        if key is not None and key in seen:
            path, ok, walker.joints, walker.known, walker.source = seen[key]
            steps.append(Step(instruction, start, walker.joints, speed, path, ok))
            sources.append((start_source, walker.source))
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
        if walker.speculation_failed:
            return None
        if not ok:
            walker.lost()
        if key is not None:
            seen[key] = (path, ok, walker.joints, walker.known, walker.source)
        steps.append(Step(instruction, start, walker.joints, speed, path, ok))
        sources.append((start_source, walker.source))
    if walker.requests:
        followed = _follow_requested(walker)
        if followed is None:
            return None
        for k, (step, (start_source, end_source)) in enumerate(zip(steps, sources)):
            if start_source is not None or end_source is not None or isinstance(step.path, PathRequest):
                exact_start, exact_end = walker.exact(step.start, start_source), walker.exact(step.end, end_source)
                assert exact_start is not None and exact_end is not None  # every path was followed
                steps[k] = Step(step.instruction, exact_start, exact_end, step.speed,
                                followed.get(id(step.path), step.path), step.ok)
    return MotionResolution(tuple(steps), tuple(walker.diagnostics))


def _follow_requested(walker: _Walker) -> dict[int, FollowedPath] | None:
    """Follow the paths the walk left, in batches by their depth in chains of paths; check what
    the walk decided on the joints their ends stood for; put each W034 where following the path
    in turn would have reported it. None if a path cannot be followed, a decision differs, or a
    W034 would repeat a report made since: the walk must be done following each in turn."""
    waves: dict[int, list[PathRequest]] = {}
    for request, _ in walker.requests:
        if id(request) not in walker.outcomes:
            waves.setdefault(walker.depth[id(request)], []).append(request)
    for depth in sorted(waves):  # a path's start path is one wave earlier, or followed already
        if not walker._follow_batch(waves[depth]):
            return None
    if any(walker.outcomes[id(r)].path is None for r, _ in walker.requests):
        return None
    if not all(walker.holds(assumed) for assumed in walker.assumed):
        return None
    inserts = []
    for request, at in walker.requests:
        move = request.move
        for found in walker.outcomes[id(request)].findings:
            key = (found.code, move.target.span, found.message)
            if key in walker._seen:  # reported since the path was followed: order would differ
                return None
            walker._seen.add(key)  # as `report` does: later reports of the same text are silent
            secondary = (Label(move.origin.span, "in this command"),) if move.origin.span != move.target.span else ()
            inserts.append((at, Diagnostic(found.code, found.severity, found.message,
                                           Label(move.target.span, "target of this path"), secondary,
                                           found.notes, found.help, found.fix, move.origin.chain)))
    for at, diagnostic in reversed(inserts):  # stable: equal positions keep their order
        walker.diagnostics.insert(at, diagnostic)
    return {id(request): path for request, _ in walker.requests
            if (path := walker.outcomes[id(request)].path) is not None}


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
        if walker.source is not None and not walker.settle():  # the arc starts at the exact tip
            walker.speculation_failed = True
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
    warn_zero = isinstance(move, ir.MoveS)
    if walker.batch:
        request = PathRequest(walker.joints, move, arc, resolved.pitch, resolved.roll, resolved.joints,
                              after=walker.source)
        walker.requests.append((request, len(walker.diagnostics)))
        after = walker.source
        walker.depth[id(request)] = 0 if after is None or id(after) in walker.outcomes else walker.depth[id(after)] + 1
        walker.move_to(resolved, move.target.span, move.origin, warn_zero=warn_zero, end_source=request)
        return request  # type: ignore[return-value]  # the placeholder of its path, until the batch
    outcome = walker.followed.get((id(move), walker.joints, resolved.joints))
    if outcome is None:
        outcome = follow(PathStart(walker.arm, walker.robot, walker.joints), move, arc, resolved.pitch,
                         resolved.roll, walker.options.resolution, resolved.joints)
    for found in outcome.findings:
        walker.report(found.code, found.severity, found.message, move.target.span,
                      "target of this path", move.origin, notes=found.notes, help=found.help,
                      fix=found.fix)
    followed = outcome.path
    if followed is None:
        return None
    end = ResolvedTarget(tuple(float(v) for v in followed.joints[-1]), resolved.pitch, resolved.roll)
    walker.move_to(end, move.target.span, move.origin, warn_zero=warn_zero)
    return followed


def check_motion(program: ir.Program, robot: RobotModel, options: CheckOptions | None = None) -> list[Diagnostic]:
    """Every problem with the program's targets, arcs and paths, in program order."""
    return list(resolve_motion(program, robot, options).diagnostics)
