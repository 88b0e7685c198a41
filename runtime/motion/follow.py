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
from kinematics.orientation import Orientation
from kinematics.path_ik import PathSolution, track_frames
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


@dataclass(frozen=True)
class Followed:
    path: FollowedPath | None  # None when the path cannot be followed (an error in `findings`)
    findings: tuple[Finding, ...] = ()


@dataclass(frozen=True, eq=False)
class PathRequest:
    """A MOVES or MOVEC to follow from the joints `start`, ending in the frame of `end_joints`
    (the solved target; without them, the frame of the end's ACL pitch and roll)."""

    start: tuple[float, ...]
    move: ir.MoveS | ir.MoveC
    arc: Arc | None
    end_pitch: float
    end_roll: float
    end_joints: tuple[float, ...] | None = None
    # the path whose last joints `start` stands for until it is followed (None: `start` is exact)
    after: "PathRequest | None" = None


def end_rotation(target: ir.PoseTarget, pitch: float, roll: float) -> np.ndarray:
    """The reachable frame at a target off the base axis, from its ACL pitch and roll."""
    x, y, _ = target.position
    return Orientation.from_acl(pitch, roll, math.atan2(y, x)).as_matrix()


def follow(walker: PathStart, move: ir.MoveS | ir.MoveC, arc: Arc | None, end_pitch: float, end_roll: float,
           resolution: Resolution, end_joints: tuple[float, ...] | None = None) -> Followed:
    """Solve the path of `move` from the start's joints; what fails comes back as findings.

    The path ends in the frame of `end_joints` (the solved target), which on the base axis is
    the only place the base angle is known; without them, the frame of pitch and roll."""
    request = PathRequest(walker.joints, move, arc, end_pitch, end_roll, end_joints)
    return follow_many(walker.arm, walker.robot, [request], resolution)[0]


def follow_many(arm: Arm, robot: RobotModel, requests: list[PathRequest], resolution: Resolution) -> list[Followed]:
    """`follow` of many paths, in chunks of about FOLLOW_SAMPLES samples solved in one set of
    numpy steps each: the same floats as one path at a time (each path alone is a chunk of
    one). A path the batch does not settle (no single branch from its start reaches every
    sample, or the joints jump) is solved alone by `kinematics.solve_path`, which says why."""
    from kinematics import cartesian_path, tip_positions

    if not requests:
        return []
    starts = np.array([r.start for r in requests], dtype=float)
    tips, start_frames = tip_positions(robot.geometry, starts), track_frames(starts.T)
    solved = [k for k, r in enumerate(requests) if r.end_joints is not None]
    finish = np.empty((len(requests), 3, 3))
    if solved:
        finish[solved] = track_frames(np.array([requests[k].end_joints for k in solved], dtype=float).T)
    for k, r in enumerate(requests):
        if r.end_joints is None:
            finish[k] = end_rotation(r.move.target, r.end_pitch, r.end_roll)
    paths = [cartesian_path.line(tips[k], r.move.target.position, start_frames[k], finish[k]) if r.arc is None
             else cartesian_path.circular(r.arc, start_frames[k], finish[k]) for k, r in enumerate(requests)]
    counts = cartesian_path.sample_counts(*cartesian_path.path_extents(paths), resolution)
    sizes = counts + 1
    out: list[Followed] = []
    first = 0
    while first < len(requests):  # chunks of about FOLLOW_SAMPLES samples: bounded memory
        last, total = first + 1, int(sizes[first])
        while last < len(requests) and total + sizes[last] <= FOLLOW_SAMPLES:
            total += int(sizes[last])
            last += 1
        out += _follow_chunk(arm, robot, requests[first:last], paths[first:last], starts[first:last],
                             counts[first:last], resolution)
        first = last
    return out


FOLLOW_SAMPLES = 4096  # path samples solved in one batch: its arrays stay in the cache


def _follow_chunk(arm: Arm, robot: RobotModel, requests: list[PathRequest], paths: list[CartesianPath],
                  starts: np.ndarray, counts: np.ndarray, resolution: Resolution) -> list[Followed]:
    from kinematics import project, rotation_angles
    from kinematics.cartesian_path import sample_paths
    from kinematics.inverse import AXIS_EPS
    from kinematics.path_ik import path_jumps, solve_path, solve_paths, unwrap_paths

    samples = sample_paths(paths, resolution, counts)
    offsets, positions = samples.offsets, samples.positions
    projection = project(positions, samples.rotations, starts[samples.owner, 0])
    solution = solve_paths(arm.solver, robot.geometry, offsets, positions, projection.pitch, projection.roll,
                           starts, projection.azimuth)
    # measured on the joints returned, not taken from the projection
    joints = np.clip(solution.track.T, robot.lower, robot.upper)
    on_axis = np.hypot(positions[:, 0], positions[:, 1]) < AXIS_EPS  # as solve_path tests it
    frames = track_frames(solution.track)
    jumps = path_jumps(robot.geometry, solution.track, offsets, samples.midpoints, on_axis, frames, positions)
    if not np.array_equal(joints, solution.track.T):  # clamped onto a limit somewhere
        frames = track_frames(joints.T)
    turned = rotation_angles(frames, samples.rotations)
    residuals = np.maximum.reduceat(turned, offsets[:-1]).tolist()  # every path has 2+ samples
    pitch, roll = unwrap_paths(projection.pitch, offsets), unwrap_paths(projection.roll, offsets)
    out = []
    for k, (r, path) in enumerate(zip(requests, paths)):
        a, b = int(offsets[k]), int(offsets[k + 1])
        if solution.clean[k] and jumps[k][0] is None:
            followed = FollowedPath(path, samples.u[a:b], joints[a:b], pitch[a:b], roll[a:b],
                                    int(solution.branch[k]), residuals[k])
            out.append(Followed(followed, _orientation_warning(followed, turned[a:b], positions[a:b])))
            continue
        # alone, as `kinematics.solve_path` explains it (every branch that starts here is tried)
        alone = solve_path(arm.solver, robot.geometry, positions[a:b], projection.pitch[a:b],
                           projection.roll[a:b], samples.midpoints[a - k:b - k - 1], r.start,
                           projection.azimuth[a:b])
        out.append(_outcome(PathStart(arm, robot, r.start), r, path, samples.u[a:b], positions[a:b],
                            samples.midpoints[a - k:b - k - 1], samples.rotations[a:b], pitch[a:b], roll[a:b],
                            alone, resolution))
    return out


def _outcome(walker: PathStart, request: PathRequest, path: CartesianPath, u: np.ndarray, positions: np.ndarray,
             midpoints: np.ndarray, rotations: np.ndarray, pitch: np.ndarray, roll: np.ndarray,
             solution: PathSolution, resolution: Resolution) -> Followed:
    """A path solved alone: what fails as a finding at the move, else the followed path."""
    from kinematics import rotation_angles

    move = request.move
    length = path.length
    finish = path.end_rotation
    if solution.failure is not None:
        i = solution.failure_index
        assert i is not None  # a failure has a sample
        where = _where(u[i], length, positions[i])
        return Followed(None, (Finding(
            "E021", Severity.ERROR,
            f"a point {where} is unreachable: {solution.failure.describe(walker.robot)}",
            notes=(f"the arm stays on the branch it starts on "
                   f"({_branch_name(solution.branch)}) for the whole move",),
            **_detour(walker, move, request.end_pitch, request.end_roll, finish, resolution,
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
            **_detour(walker, move, request.end_pitch, request.end_roll, finish, resolution,
                      (("path_fraction", round(float(0.5 * (u[i] + u[i + 1])), 4)),))),))
    joints = np.clip(solution.joints, walker.robot.lower, walker.robot.upper)
    followed = FollowedPath(path, u, joints, pitch, roll, solution.branch, math.nan)
    return _measured(followed, rotation_angles(track_frames(joints.T), rotations), positions)


def _measured(followed: FollowedPath, turned: np.ndarray, positions: np.ndarray) -> Followed:
    """The path with its orientation residual (`turned`: per sample, rad), and W034 if large."""
    followed = dataclasses.replace(followed, max_residual=float(turned.max()) if turned.size else 0.0)
    return Followed(followed, _orientation_warning(followed, turned, positions))


def _orientation_warning(followed: FollowedPath, turned: np.ndarray, positions: np.ndarray) -> tuple[Finding, ...]:
    """W034 if the path's residual (its largest `turned`) is large."""
    if not followed.max_residual > PATH_ORIENTATION_WARNING:
        return ()
    i = int(np.argmax(turned))
    return (Finding(
        "W034", Severity.WARNING,
        f"the SLERP orientation along this path is not reachable with 5 DOF; it is "
        f"projected, up to {math.degrees(followed.max_residual):.1f} deg away "
        f"{_where(followed.u[i], followed.path.length, positions[i])}",
        notes=("a 5-DOF arm keeps its tool axis in the vertical plane through the base "
               "axis and the tip, which turns along this path",)),)


def _where(u: float | np.floating[Any], length: float, point: np.ndarray) -> str:
    coords = ", ".join(f"{float(v) * 1000:.1f}" for v in point)
    return f"{u * 100:.0f}% along the path ({u * length * 1000:.1f} mm, at ({coords}) mm)"


def _branch_name(branch: int) -> str:
    from kinematics import BRANCH_NAMES

    return BRANCH_NAMES[branch]


def _line_alone(arm: Arm, robot: RobotModel, joints: tuple[float, ...], target_position: Any,
                finish: np.ndarray, resolution: Resolution) -> PathSolution:
    """The joints along a straight line from `joints` to a target frame, as `follow` solves it."""
    from kinematics import cartesian_path, project, solve_path, tip_positions

    start = np.array([joints], dtype=float)
    path = cartesian_path.line(tip_positions(robot.geometry, start)[0], target_position,
                               track_frames(start.T)[0], finish)
    samples = cartesian_path.sample_paths([path], resolution)
    projection = project(samples.positions, samples.rotations, joints[0])
    return solve_path(arm.solver, robot.geometry, samples.positions, projection.pitch, projection.roll,
                      samples.midpoints, joints, projection.azimuth)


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
            first = _line_alone(walker.arm, walker.robot, walker.joints, point, frame, resolution)
            if not first.ok:
                continue
            second = _line_alone(walker.arm, walker.robot, tuple(first.joints[-1]), end, finish, resolution)
            if second.ok:
                mm = ", ".join(f"{round(v * 1000, 1) + 0.0:.1f}" for v in point)
                return {"help": f"go through an intermediate position first, e.g. add "
                                f"`MOVES XYZPR({mm}, {math.degrees(pitch):.1f}, {math.degrees(roll):.1f})` "
                                f"before this line: both halves can be followed; or use MOVEJ where "
                                f"the path need not be straight",
                        "fix": fix + (("via_mm", [round(float(v) * 1000, 1) for v in point]),)}
    return {"help": "add an intermediate position, or use MOVEJ where the path need not be straight",
            "fix": fix}
