"""`robolang fk` and `robolang ik`: quick kinematics checks from the shell (mm and degrees)."""

from __future__ import annotations

import argparse
import json
import math
import sys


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
    ik.add_argument("values", nargs="+", type=float, metavar="V")
    ik.add_argument("--rpy", action="store_true", help="six values: x y z roll pitch yaw")
    ik.add_argument("--seed", nargs=5, type=float, metavar="J", help="seed joints in degrees")
    ik.add_argument("--tolerance", type=float, default=None, metavar="DEG",
                    help="with --rpy: fail if the orientation is further than this from reachable "
                         "(default: project onto the reachable orientations and report the residual)")
    ik.add_argument("--json", action="store_true", help="print JSON instead of text")
    ik.set_defaults(func=run_ik)


def _arm(args):
    from kinematics import Arm, load_robot
    return Arm.from_model(load_robot(getattr(args, "robot", None)))


LARGEST = 1e6  # mm or deg: anything beyond is a typo, not a pose


def _finite(values, what: str) -> bool:
    bad = [v for v in values if not (math.isfinite(v) and abs(v) <= LARGEST)]
    if bad:
        print(f"robolang: error: {what} must be finite numbers within ±{LARGEST:g}, got {bad[0]}",
              file=sys.stderr)
    return not bad


def run_fk(args: argparse.Namespace) -> int:
    if not _finite(args.joints, "joint angles"):
        return 2
    arm = _arm(args)
    q = [math.radians(v) for v in args.joints]
    pose = arm.forward(q)
    x, y, z = (float(v) * 1000 for v in pose.positions[0])
    pitch, roll = math.degrees(pose.pitch[0]), math.degrees(pose.roll[0])
    limits = [j.name for j, v in zip(arm.model.joints, q) if not j.lower <= v <= j.upper]
    result = {"x_mm": x, "y_mm": y, "z_mm": z, "pitch_deg": pitch, "roll_deg": roll,
              "rpy_deg": [roll, -pitch, math.degrees(math.atan2(y, x)) if math.hypot(x, y) > 1e-9
                          else args.joints[0]],
              "outside_limits": limits}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"tip      x {x:.3f}  y {y:.3f}  z {z:.3f} mm")
        print(f"ACL      pitch {pitch:.3f}  roll {roll:.3f} deg")
        r, p, yw = result["rpy_deg"]
        print(f"RPY      roll {r:.3f}  pitch {p:.3f}  yaw {yw:.3f} deg")
        if limits:
            print(f"warning: outside joint limits: {', '.join(limits)}")
    return 0


def run_ik(args: argparse.Namespace) -> int:
    count = 6 if args.rpy else 5
    if len(args.values) != count:
        form = "X Y Z ROLL PITCH YAW" if args.rpy else "X Y Z PITCH ROLL"
        print(f"robolang ik: error: expected {count} values ({form}), got {len(args.values)}",
              file=sys.stderr)
        return 2
    if not _finite(args.values, "pose values") or not _finite(args.seed or [], "seed angles"):
        return 2
    if args.tolerance is not None and not (args.rpy and math.isfinite(args.tolerance) and args.tolerance >= 0):
        print("robolang ik: error: --tolerance takes a finite number of degrees >= 0, with --rpy",
              file=sys.stderr)
        return 2
    import numpy as np

    from kinematics import BRANCH_NAMES
    from kinematics.inverse import candidates

    arm = _arm(args)
    seed = tuple(math.radians(v) for v in args.seed) if args.seed else arm.model.home
    position = tuple(v / 1000 for v in args.values[:3])
    residual = None
    if args.rpy:
        roll, pitch, yaw = (math.radians(v) for v in args.values[3:])
        tol = math.radians(args.tolerance) if args.tolerance is not None else None
        pose = arm.solve_rpy(position, roll, pitch, yaw, seed, tol)
        solution, acl_pitch, acl_roll, residual = pose.solution, pose.pitch, pose.roll, pose.residual
    else:
        acl_pitch, acl_roll = (math.radians(v) for v in args.values[3:])
        solution = arm.solve(position, acl_pitch, acl_roll, seed)
    raw, _, _ = candidates(arm.solver, np.array([position]), np.array([acl_pitch]),
                           np.array([acl_roll]), np.array([seed[0]]))
    result = {
        "ok": solution.ok,
        "joints_deg": [math.degrees(v) for v in solution.joints] if solution.ok else None,
        "branch": BRANCH_NAMES[solution.branch] if solution.ok else None,
        "reason": None if solution.ok else solution.failure.describe(arm.model),
        "pitch_deg": math.degrees(acl_pitch), "roll_deg": math.degrees(acl_roll),
        "orientation_residual_deg": None if residual is None else math.degrees(residual),
        "branches": [{"branch": name, "raw_joints_deg": [math.degrees(v) for v in raw[:, i, 0]]}
                     for i, name in enumerate(BRANCH_NAMES)],
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        if residual is not None:
            print(f"orientation projected to ACL pitch {result['pitch_deg']:.3f}, roll "
                  f"{result['roll_deg']:.3f} deg (residual {result['orientation_residual_deg']:.4f} deg)")
        if solution.ok:
            joints = "  ".join(f"{v:.3f}" for v in result["joints_deg"])
            print(f"joints   {joints} deg   ({result['branch']})")
        else:
            print(f"no solution: {result['reason']}")
    return 0 if solution.ok else 1
