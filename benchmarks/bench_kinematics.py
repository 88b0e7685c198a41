"""Kinematics throughput: batched IK and FK (poses/s) and one scalar IK call (us).

Run: python benchmarks/bench_kinematics.py [--poses N]
Goals (issue 2): batched IK with all branches and selection >= 2 M poses/s on one core,
batched FK >= 3 M poses/s, one scalar IK call < 20 us. Best of several repeats is reported,
because the machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from kinematics import Solver, default_robot, forward, solve_batch, solve_one  # noqa: E402
from timing import best_of  # noqa: E402  (benchmarks/timing.py)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    robot = default_robot()
    solver = Solver.from_model(robot)
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.lower, robot.upper, (args.poses, 5))
    poses = forward(robot.geometry, q)
    seed = np.array(robot.home)

    t_fk = best_of(args.repeats, lambda: forward(robot.geometry, q))
    t_ik = best_of(args.repeats, lambda: solve_batch(solver, poses.positions, poses.pitch, poses.roll, seed))
    result = solve_batch(solver, poses.positions, poses.pitch, poses.roll, seed)

    calls = 20_000
    inputs = [(*poses.positions[i], poses.pitch[i], poses.roll[i]) for i in range(calls)]
    home = robot.home

    def scalar() -> None:
        for x, y, z, p, r in inputs:
            solve_one(solver, x, y, z, p, r, home)

    t_scalar = best_of(args.repeats, scalar)
    print(f"poses: {args.poses:,} random configurations over the joint space (all reachable: "
          f"{result.ok.mean():.0%} solved), seed = home")
    print(f"batched FK (positions + rotations): {args.poses / t_fk / 1e6:.2f} M poses/s")
    print(f"batched IK (4 branches, limits, nearest-seed selection): {args.poses / t_ik / 1e6:.2f} M poses/s")
    print(f"scalar IK (solve_one): {t_scalar / calls * 1e6:.1f} us per call")


if __name__ == "__main__":
    main()
