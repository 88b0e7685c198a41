"""Following a MOVES or MOVEC path before anything moves: every sample solved on one branch.

Builds the tool path from the current joints to the target (line or arc, orientation by SLERP,
projected onto what 5 DOF reach), solves it with `kinematics.path_ik`, and turns what fails into
diagnostics at the move's line, saying where along the path (percent and mm), why, and what to do.
The trajectory generator times exactly these samples, so check and dry run cannot disagree.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics.arc import Arc
from kinematics.arm import Arm
from kinematics.cartesian_path import CartesianPath, Resolution
from kinematics.orientation import Orientation, OrientationProjection
from kinematics.path_ik import PathSolution
from kinematics.robot import RobotModel
from lang import ir
from lang.diagnostics import Severity

# SLERP between two reachable frames generally leaves the reachable set in between; the planner
# projects it (the dry run reports the residual per move). Only large departures are warned.
PATH_ORIENTATION_WARNING = math.radians(5.0)


@dataclass(frozen=True)
class FollowedPath:
    """A path the arm can follow: its geometry, samples and the joints along it."""

    path: CartesianPath
    u: np.ndarray  # (K,) sample parameters
    joints: np.ndarray  # (K, 5)
    pitch: np.ndarray  # (K,) ACL pitch of the SLERP orientation projected onto the reachable set
    roll: np.ndarray  # (K,) unwrapped along the path
    branch: int
    max_residual: float  # rad: largest angle between the joints' frames (FK) and the SLERP frames


Fix = tuple[tuple[str, object], ...]  # lang.diagnostics.Diagnostic.fix


@dataclass(frozen=True)
class PathStart:
    """Where a path is followed from: the arm model and its joints before the move."""

    arm: Arm
    robot: RobotModel
    joints: tuple[float, ...]


@dataclass(frozen=True)
class Finding:
    """A problem with a path, reported by the caller at the move's target (as data, so this
    module needs nothing of the program walk that calls it)."""

    code: str
    severity: Severity
    message: str
    notes: tuple[str, ...] = ()
    help: str | None = None
    fix: Fix = ()


@dataclass(frozen=True, eq=False)
class Pending:
    """What is left of a path's check after `follow(defer=True)`: the jump test and the
    orientation residual, run for many paths at once by `finish_pending`."""

    track: np.ndarray  # (5, K) the branch's joints along the path, unclipped
    midpoints: np.ndarray  # (K-1, 3)
    on_axis: np.ndarray  # (K,) bool
    rotations: np.ndarray  # (K, 3, 3) the SLERP frames
    positions: np.ndarray  # (K, 3)


@dataclass(frozen=True)
class Followed:
    path: FollowedPath | None  # None when the path cannot be followed (an error in `findings`)
    findings: tuple[Finding, ...] = ()
    # with `defer`: the checks still to run; `path.max_residual` is NaN until `finish_pending`
    pending: Pending | None = None


def end_rotation(target: ir.PoseTarget, pitch: float, roll: float) -> np.ndarray:
    """The reachable frame at a target off the base axis, from its ACL pitch and roll."""
    x, y, _ = target.position
    return Orientation.from_acl(pitch, roll, math.atan2(y, x)).as_matrix()


def _frame(joints: tuple[float, ...]) -> np.ndarray:
    """The tool frame of one joint vector: forward kinematics' rotation, without the rest."""
    from kinematics import Orientation

    frame: np.ndarray = Orientation.from_acl(joints[1] + joints[2] + joints[3], joints[4], joints[0]).as_matrix()
    return frame


def _solve(arm: Arm, robot: RobotModel, joints: tuple[float, ...], target_position: Any,
           finish: np.ndarray, arc: Arc | None, resolution: Resolution, defer: bool = False
           ) -> tuple[CartesianPath, np.ndarray, np.ndarray, np.ndarray, OrientationProjection,
                      np.ndarray, PathSolution]:
    """Sample and solve a line (or `arc`) from `joints` to a target frame; no reporting."""
    from kinematics import cartesian_path, project, solve_path, tip_positions

    position, rotation = tip_positions(robot.geometry, joints)[0], _frame(joints)
    if arc is None:
        path = cartesian_path.line(position, target_position, rotation, finish)
    else:
        path = cartesian_path.circular(arc, rotation, finish)
    u = path.grid(resolution)
    positions = path.positions(u)
    rotations = path.rotations(u)
    projection = project(positions, rotations, joints[0])
    midpoints = path.positions(0.5 * (u[:-1] + u[1:]))
    solution = solve_path(arm.solver, robot.geometry, positions, projection.pitch, projection.roll,
                          midpoints, joints, projection.azimuth, defer_jumps=defer)
    return path, u, positions, midpoints, projection, rotations, solution


def follow(walker: PathStart, move: ir.MoveS | ir.MoveC, arc: Arc | None, end_pitch: float, end_roll: float,
           resolution: Resolution, end_joints: tuple[float, ...] | None = None,
           defer: bool = False) -> Followed:
    """Solve the path of `move` from the start's joints; what fails comes back as findings.

    The path ends in the frame of `end_joints` (the solved target), which on the base axis is
    the only place the base angle is known; without them, the frame of pitch and roll.
    `defer`: where the start fixes the branch and every sample is reachable, leave the jump test
    and the orientation residual in `Followed.pending` for `finish_pending` (the end joints and
    samples are final either way)."""
    from kinematics import Orientation, rotation_angles
    from kinematics.inverse import AXIS_EPS
    from kinematics.path_ik import unwrap

    if end_joints is None:
        finish = end_rotation(move.target, end_pitch, end_roll)
    else:
        finish = _frame(end_joints)
    path, u, positions, midpoints, projection, rotations, solution = _solve(
        walker.arm, walker.robot, walker.joints, move.target.position, finish, arc, resolution, defer)
    length = path.length
    if solution.failure is not None:
        i = solution.failure_index
        assert i is not None  # a failure has a sample
        where = _where(u[i], length, positions[i])
        return Followed(None, (Finding(
            "E021", Severity.ERROR,
            f"a point {where} is unreachable: {solution.failure.describe(walker.robot)}",
            notes=(f"the arm stays on the branch it starts on "
                   f"({_branch_name(solution.branch)}) for the whole move",),
            **_detour(walker, move, end_pitch, end_roll, finish, resolution,
                      (("path_fraction", round(float(u[i]), 4)),
                       ("position_mm", [round(float(v) * 1000, 1) for v in positions[i]])))),))
    if solution.jump_index is not None:
        i = solution.jump_index
        where = _where(0.5 * (u[i] + u[i + 1]), length, midpoints[i])
        return Followed(None, (Finding(
            "E022", Severity.ERROR,
            f"the joints jump {where}: no continuous motion of this branch follows the path "
            f"(between two samples the arm would leave the path by {solution.jump_deviation * 1000:.1f} mm "
            f"and turn the tool {math.degrees(solution.jump_angle):.0f} deg away from it)",
            notes=("this happens where the path passes through or near a singularity, "
                   "e.g. the tip crossing the base axis",),
            **_detour(walker, move, end_pitch, end_roll, finish, resolution,
                      (("path_fraction", round(float(0.5 * (u[i] + u[i + 1])), 4)),))),))
    # measured on the joints returned, not taken from the projection
    joints = np.clip(solution.joints, walker.robot.lower, walker.robot.upper)
    followed = FollowedPath(path, u, joints, unwrap(projection.pitch), unwrap(projection.roll),
                            solution.branch, math.nan)
    if not solution.jumps_checked:
        on_axis = np.hypot(positions[:, 0], positions[:, 1]) < AXIS_EPS  # as solve_path tests it
        return Followed(followed, (), Pending(solution.joints.T, midpoints, on_axis, rotations, positions))
    # the joints' tool frames (forward kinematics' rotations, without the positions)
    turned = rotation_angles(Orientation.from_acl(joints[:, 1] + joints[:, 2] + joints[:, 3], joints[:, 4],
                                                     joints[:, 0]).as_matrix(), rotations)
    return _measured(followed, turned, positions)


def _measured(followed: FollowedPath, turned: np.ndarray, positions: np.ndarray) -> Followed:
    """The path with its orientation residual (`turned`: per sample, rad), and W034 if large."""
    residual = float(turned.max()) if turned.size else 0.0
    findings: tuple[Finding, ...] = ()
    if residual > PATH_ORIENTATION_WARNING:
        i = int(np.argmax(turned))
        findings = (Finding(
            "W034", Severity.WARNING,
            f"the SLERP orientation along this path is not reachable with 5 DOF; it is "
            f"projected, up to {math.degrees(residual):.1f} deg away "
            f"{_where(followed.u[i], followed.path.length, positions[i])}",
            notes=("a 5-DOF arm keeps its tool axis in the vertical plane through the base "
                   "axis and the tip, which turns along this path",)),)
    return Followed(dataclasses.replace(followed, max_residual=residual), findings)


def finish_pending(robot: RobotModel, paths: list[tuple[FollowedPath, Pending]]) -> list[Followed] | None:
    """The deferred checks of many followed paths at once: each path with its residual and its
    W034, as `follow` without `defer` gives; None if any path jumps (the caller then checks the
    program again without deferring, so what it reports is exactly what `follow` reports)."""
    from kinematics import Orientation, rotation_angles
    from kinematics.path_ik import first_jumps

    out: list[Followed] = []
    start = 0
    while start < len(paths):  # chunks of about FINISH_SAMPLES samples: their arrays stay in cache
        end, size = start, 0
        while end < len(paths) and (end == start or size + paths[end][0].u.size <= FINISH_SAMPLES):
            size += paths[end][0].u.size
            end += 1
        chunk = paths[start:end]
        start = end
        jumps = first_jumps(robot.geometry, [p.track for _, p in chunk], [p.midpoints for _, p in chunk],
                            [p.on_axis for _, p in chunk])
        if any(index is not None for index, _, _ in jumps):
            return None
        joints = np.concatenate([f.joints for f, _ in chunk])
        turned = rotation_angles(Orientation.from_acl(joints[:, 1] + joints[:, 2] + joints[:, 3], joints[:, 4],
                                                         joints[:, 0]).as_matrix(),
                                  np.concatenate([p.rotations for _, p in chunk]))
        bounds = np.cumsum([0] + [f.joints.shape[0] for f, _ in chunk]).tolist()
        out += [_measured(f, turned[a:b], p.positions) for (f, p), a, b in zip(chunk, bounds[:-1], bounds[1:])]
    return out


FINISH_SAMPLES = 2048  # path samples per batch of deferred checks


def _where(u: float | np.floating[Any], length: float, point: np.ndarray) -> str:
    coords = ", ".join(f"{float(v) * 1000:.1f}" for v in point)
    return f"{u * 100:.0f}% along the path ({u * length * 1000:.1f} mm, at ({coords}) mm)"


def _branch_name(branch: int) -> str:
    from kinematics import BRANCH_NAMES

    return BRANCH_NAMES[branch]


DETOUR_OFFSETS = (0.03, 0.06, 0.1, 0.15)  # m: how far from the straight line a detour may go


def _detour(walker: PathStart, move: ir.MoveS | ir.MoveC, pitch: float, roll: float,
            finish: np.ndarray, resolution: Resolution, fix: Fix) -> dict[str, Any]:
    """Help for a MOVES that cannot be followed: an intermediate position that splits it into two
    straight moves the arm can follow, found by trying points beside the middle of the line."""
    if isinstance(move, ir.MoveC):
        return {"help": "choose a via point that keeps the arc inside the workspace, or split the arc",
                "fix": fix}
    start = walker.arm.forward(walker.joints).positions[0]
    end = np.asarray(move.target.position, dtype=float)
    middle = 0.5 * (start + end)
    direction = end - start
    side = np.cross(direction, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-9:  # a vertical line: step aside horizontally
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    up = np.array([0.0, 0.0, 1.0])
    for offset in DETOUR_OFFSETS:
        for shift in (side, -side, up, -up):
            point = middle + offset * shift
            via = walker.arm.solve(point, pitch, roll, walker.joints)
            if not via.ok:
                continue
            frame = end_rotation(ir.PoseTarget(tuple(point), move.target.orientation, move.target.span),
                                 pitch, roll)
            first = _solve(walker.arm, walker.robot, walker.joints, point, frame, None, resolution)[-1]
            if not first.ok:
                continue
            second = _solve(walker.arm, walker.robot, tuple(first.joints[-1]), end, finish, None,
                            resolution)[-1]
            if second.ok:
                mm = ", ".join(f"{round(v * 1000, 1) + 0.0:.1f}" for v in point)
                return {"help": f"go through an intermediate position first, e.g. add "
                                f"`MOVES XYZPR({mm}, {math.degrees(pitch):.1f}, {math.degrees(roll):.1f})` "
                                f"before this line: both halves can be followed; or use MOVEJ where "
                                f"the path need not be straight",
                        "fix": fix + (("via_mm", [round(float(v) * 1000, 1) for v in point]),)}
    return {"help": "add an intermediate position, or use MOVEJ where the path need not be straight",
            "fix": fix}
