"""`robolang fk` and `robolang ik`: quick kinematics checks from the shell (mm and degrees)."""

from __future__ import annotations

import argparse
import json
import math
import sys

from .common import EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, load_robot


def register(subparsers) -> None:
    fk = subparsers.add_parser(
        "fk", help="forward kinematics: joint angles (deg) to tool pose",
        description="Print the tool pose for five joint angles in degrees.")
    fk.add_argument("joints", nargs=5, type=float, metavar="J", help="joint angles in degrees")
    fk.add_argument("--json", action="store_true", help="print JSON instead of text")
    fk.set_defaults(func=run_fk)

    ik = subparsers.add_parser(
        "ik", help="inverse kinematics: tool pose to joint angles (deg), every branch",
        description="Solve a pose given as X Y Z PITCH ROLL (mm, deg; ACL's five values) or, "
                    "with --rpy, X Y Z ROLL PITCH YAW (the six-value form). Lists every branch "
                    "and the one chosen nearest the seed (default: home).")
    ik.add_argument("values", nargs="+", type=float, metavar="V",
                    help="X Y Z PITCH ROLL (mm, deg), or with --rpy X Y Z ROLL PITCH YAW")
    ik.add_argument("--rpy", action="store_true", help="six values: x y z roll pitch yaw")
    ik.add_argument("--seed", nargs=5, type=float, metavar="J", help="seed joints in degrees")
    ik.add_argument("--tolerance", type=float, default=None, metavar="DEG",
                    help="with --rpy: fail if the orientation is further than this from reachable "
                         "(default: project onto the reachable orientations and report the residual)")
    ik.add_argument("--json", action="store_true", help="print JSON instead of text")
    ik.set_defaults(func=run_ik)


def _arm(args):
    from kinematics import Arm

    return Arm.from_model(load_robot(args))


LARGEST = 1e6  # mm or deg: anything beyond is a typo, not a pose


def _finite(values, what: str) -> bool:
    bad = [v for v in values if not (math.isfinite(v) and abs(v) <= LARGEST)]
    if bad:
        print(f"robolang: error: {what} must be finite numbers within ±{LARGEST:g}, got {bad[0]}",
              file=sys.stderr)
    return not bad


def run_fk(args: argparse.Namespace) -> int:
    if not _finite(args.joints, "joint angles"):
        return EXIT_USAGE
    from kinematics import Orientation

    arm = _arm(args)
    q = [math.radians(v) for v in args.joints]
    pose = arm.forward(q)
    x, y, z = (float(v) * 1000 for v in pose.positions[0])
    pitch, roll = math.degrees(pose.pitch[0]), math.degrees(pose.roll[0])
    limits = [j.name for j, v in zip(arm.model.joints, q) if not j.lower <= v <= j.upper]
    # pose.pitch and pose.roll face the tip; on the base axis the arm plane is the base angle's,
    # turned half a turn when the arm reaches back over the base (forward's pitch = pi - P there)
    if math.hypot(x, y) > 1e-9:
        azimuth = math.atan2(y, x)
        yaw = math.degrees(azimuth)
    else:
        turn = 180.0 if x * math.cos(q[0]) + y * math.sin(q[0]) < 0.0 else 0.0  # reaching back
        azimuth = q[0] + math.radians(turn)
        yaw = args.joints[0] + turn  # the base angle as typed, not through radians and back
    rpy_roll, rpy_pitch, _ = Orientation.from_acl(pose.pitch[0], pose.roll[0], azimuth).as_rpy()
    rpy = [math.degrees(rpy_roll), math.degrees(rpy_pitch), yaw]  # the yaw is the azimuth exactly
    result = {"x_mm": x, "y_mm": y, "z_mm": z, "pitch_deg": pitch, "roll_deg": roll,
              "rpy_deg": rpy, "outside_limits": limits}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"tip      x {x:.3f}  y {y:.3f}  z {z:.3f} mm")
        print(f"ACL      pitch {pitch:.3f}  roll {roll:.3f} deg")
        r, p, yw = rpy
        print(f"RPY      roll {r:.3f}  pitch {p:.3f}  yaw {yw:.3f} deg")
        if limits:
            print(f"warning: outside joint limits: {', '.join(limits)}")
    return EXIT_OK


def run_ik(args: argparse.Namespace) -> int:
    count = 6 if args.rpy else 5
    if len(args.values) != count:
        form = "X Y Z ROLL PITCH YAW" if args.rpy else "X Y Z PITCH ROLL"
        print(f"robolang ik: error: expected {count} values ({form}), got {len(args.values)}",
              file=sys.stderr)
        return EXIT_USAGE
    if not _finite(args.values, "pose values") or not _finite(args.seed or [], "seed angles"):
        return EXIT_USAGE
    if args.tolerance is not None and not (args.rpy and math.isfinite(args.tolerance) and args.tolerance >= 0):
        print("robolang ik: error: --tolerance takes a finite number of degrees >= 0, with --rpy",
              file=sys.stderr)
        return EXIT_USAGE
    from kinematics import BRANCH_NAMES, Orientation
    from kinematics.inverse_scalar import solve_branches

    arm = _arm(args)
    seed = tuple(math.radians(v) for v in args.seed) if args.seed else arm.model.home
    position = (args.values[0] / 1000, args.values[1] / 1000, args.values[2] / 1000)
    residual = axis_base = None
    if args.rpy:
        roll, pitch, yaw = (math.radians(v) for v in args.values[3:])
        tol = math.radians(args.tolerance) if args.tolerance is not None else None
        pose = arm.solve_rpy(position, roll, pitch, yaw, seed, tol)
        solution, acl_pitch, acl_roll, residual = pose.solution, pose.pitch, pose.roll, pose.residual
        axis_base = pose.azimuth
    else:
        acl_pitch, acl_roll = (math.radians(v) for v in args.values[3:])
        solution = arm.solve(position, acl_pitch, acl_roll, seed)
    x, y, z = position
    branches = solve_branches(arm.solver, x, y, z, acl_pitch, acl_roll, seed, axis_base)
    result = {
        "ok": solution.ok,
        "joints_deg": [math.degrees(v) for v in solution.joints] if solution.ok else None,
        "branch": BRANCH_NAMES[solution.branch] if solution.ok else None,
        "reason": None if solution.ok else solution.failure.describe(arm.model),
        "pitch_deg": math.degrees(acl_pitch), "roll_deg": math.degrees(acl_roll),
        "orientation_residual_deg": None if residual is None else math.degrees(residual),
        "branches": [_branch_entry(arm, name, b, solution) for name, b in zip(BRANCH_NAMES, branches)],
    }
    if solution.ok:  # measured on the joints returned: forward kinematics against the request
        if args.rpy:
            requested = Orientation.from_rpy(roll, pitch, yaw)
        else:
            on_axis = math.hypot(position[0], position[1]) < 1e-12
            yaw_plane = solution.joints[0] if on_axis else math.atan2(position[1], position[0])
            requested = Orientation.from_acl(acl_pitch, acl_roll, yaw_plane)
        angle, error = arm.pose_error(solution.joints, position, requested)
        result["check"] = {"position_error_mm": error * 1000, "orientation_error_deg": math.degrees(angle)}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        if residual is not None:
            how = "measured on the joints returned" if solution.ok else "of the projection"
            print(f"orientation projected to ACL pitch {result['pitch_deg']:.3f}, roll "
                  f"{result['roll_deg']:.3f} deg (residual {result['orientation_residual_deg']:.4f} deg, "
                  f"{how})")
        if solution.ok:
            joints = "  ".join(f"{v:.3f}" for v in result["joints_deg"])
            print(f"joints   {joints} deg   ({result['branch']})")
            check = result["check"]
            print(f"check    forward kinematics of these joints: tip {check['position_error_mm']:.2g} mm, "
                  f"frame {check['orientation_error_deg']:.2g} deg from the request")
        else:
            print(f"no solution: {result['reason']}")
        print("branches:" if residual is None else "branches (of the projected orientation):")
        for entry in result["branches"]:
            joints = ("  ".join(f"{v:8.3f}" for v in entry["joints_deg"]) if entry["joints_deg"]
                      else "      --")
            state = ("valid, chosen" if entry["chosen"] else "valid") if entry["valid"] else entry["reason"]
            print(f"  {entry['branch']:<18} {joints}   {state}")
    return EXIT_OK if solution.ok else EXIT_PROBLEMS


def _branch_entry(arm, name: str, branch, chosen) -> dict:
    """One branch for the listing: its joints (wrapped if valid, raw if past a limit, none if out
    of reach), whether it is valid and chosen, or why not."""
    from kinematics import FailureKind

    far = branch.failure is not None and branch.failure.kind is not FailureKind.JOINT_LIMIT
    return {"branch": name, "valid": branch.ok,
            "chosen": chosen.ok and branch.ok and branch.branch == chosen.branch,
            "joints_deg": None if far else [math.degrees(v) for v in branch.joints],
            "reason": None if branch.ok else branch.failure.describe(arm.model)}
