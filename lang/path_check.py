"""Following a MOVES or MOVEC path before anything moves: every sample solved on one branch.

Builds the tool path from the current joints to the target (line or arc, orientation by SLERP,
projected onto what 5 DOF reach), solves it with `kinematics.path_ik`, and turns what fails into
diagnostics at the move's line, saying where along the path (percent and mm), why, and what to do.
The trajectory generator times exactly these samples, so check and dry run cannot disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import ir
from .diagnostics import Severity

# SLERP between two reachable frames generally leaves the reachable set in between; the planner
# projects it (the dry run reports the residual per move). Only large departures are warned.
PATH_ORIENTATION_WARNING = math.radians(5.0)


@dataclass(frozen=True)
class FollowedPath:
    """A path the arm can follow: its geometry, samples and the joints along it."""

    path: object  # kinematics.cartesian_path.CartesianPath
    u: np.ndarray  # (K,) sample parameters
    joints: np.ndarray  # (K, 5)
    pitch: np.ndarray  # (K,) ACL pitch of the SLERP orientation projected onto the reachable set
    roll: np.ndarray  # (K,) unwrapped along the path
    branch: int
    max_residual: float  # rad: largest orientation projection along the path


def end_rotation(target: ir.PoseTarget, pitch: float, roll: float) -> np.ndarray:
    """The reachable frame at the target: the one the arm is in when the move ends."""
    from kinematics import tool_rotations

    x, y, _ = target.position
    yaw = math.atan2(y, x)
    return tool_rotations(yaw, pitch, roll)


def follow(walker, move, arc, end_pitch: float, end_roll: float, resolution) -> FollowedPath | None:
    """Solve the path of `move` from the walker's joints; report and return None if it fails."""
    from kinematics import cartesian_path, project, solve_path
    from kinematics.path_ik import unwrap

    pose = walker.arm.forward(walker.joints)
    start_rotation = pose.rotations[0]
    finish = end_rotation(move.target, end_pitch, end_roll)[None][0]
    if arc is None:
        path = cartesian_path.line(pose.positions[0], move.target.position, start_rotation, finish)
    else:
        path = cartesian_path.circular(arc, start_rotation, finish)
    u = path.grid(resolution)
    positions = path.positions(u)
    projection = project(positions, path.rotations(u), walker.joints[0])
    midpoints = path.positions(0.5 * (u[:-1] + u[1:]))
    solution = solve_path(walker.arm.solver, walker.robot.geometry, positions, projection.pitch,
                          projection.roll, midpoints, walker.joints)
    length = path.length
    if solution.failure is not None:
        i = solution.failure_index
        where = _where(u[i], length, positions[i])
        walker.report("E021", Severity.ERROR,
                      f"the path is unreachable {where}: {solution.failure.describe(walker.robot)}",
                      move.target.span, "target of this path", move.origin,
                      notes=(f"the arm stays on the branch it starts on "
                             f"({_branch_name(solution.branch)}) for the whole move",),
                      help=_detour_help(move),
                      fix=(("path_fraction", round(float(u[i]), 4)),
                           ("position_mm", [round(float(v) * 1000, 1) for v in positions[i]])))
        return None
    if solution.jump_index is not None:
        i = solution.jump_index
        where = _where(0.5 * (u[i] + u[i + 1]), length, midpoints[i])
        walker.report("E022", Severity.ERROR,
                      f"the joints jump {where}: no continuous motion of this branch follows the path "
                      f"(between two samples the arm would leave the path by {solution.jump_deviation * 1000:.1f} mm "
                      f"and turn the tool {math.degrees(solution.jump_angle):.0f} deg away from it)",
                      move.target.span, "target of this path", move.origin,
                      notes=("this happens where the path passes through or near a singularity, "
                             "e.g. the tip crossing the base axis",),
                      help=_detour_help(move),
                      fix=(("path_fraction", round(float(0.5 * (u[i] + u[i + 1])), 4)),))
        return None
    residual = float(projection.residual.max()) if projection.residual.size else 0.0
    if residual > PATH_ORIENTATION_WARNING:
        i = int(np.argmax(projection.residual))
        walker.report("W034", Severity.WARNING,
                      f"the SLERP orientation along this path is not reachable with 5 DOF; it is "
                      f"projected, up to {math.degrees(residual):.1f} deg away {_where(u[i], length, positions[i])}",
                      move.target.span, "target of this path", move.origin,
                      notes=("a 5-DOF arm keeps its tool axis in the vertical plane through the base "
                             "axis and the tip, which turns along this path",))
    return FollowedPath(path, u, np.clip(solution.joints, walker.robot.lower, walker.robot.upper),
                        unwrap(projection.pitch), unwrap(projection.roll), solution.branch, residual)


def _where(u: float, length: float, point) -> str:
    coords = ", ".join(f"{float(v) * 1000:.1f}" for v in point)
    return f"{u * 100:.0f}% along the path ({u * length * 1000:.1f} mm, at ({coords}) mm)"


def _branch_name(branch: int) -> str:
    from kinematics import BRANCH_NAMES

    return BRANCH_NAMES[branch]


def _detour_help(move) -> str:
    if isinstance(move, ir.MoveC):
        return "choose a via point that keeps the arc inside the workspace, or split the arc"
    return "add an intermediate position, or use MOVEJ where the path need not be straight"
