"""Fly-by zones (issue 14): what blending saves, and that it stays inside its bounds.

Run: python benchmarks/bench_zones.py [N]   (N random programs for the last line, default 120)
For examples/palletize.robot and examples/pick_and_place.robot against their zone versions
(examples/*_zones.robot: zones at the approach points, the pick and place points FINE):
- cycle time planned (dry run), and simulated with the in-position waits at every FINE stop
  (the robot file's band and timeout, as `robolang run` does);
- the blended tool path's largest distance from its corner, against the zone (must be <= zone);
- the joint limits' peak use through the blends, velocity and acceleration, sampled at every
  setpoint of every blend (must be <= 1.0).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from kinematics import default_robot  # noqa: E402
from runtime.motion.check import check_file  # noqa: E402
from runtime.motion.setpoints import collect  # noqa: E402

PAIRS = (("examples/palletize.robot", "examples/palletize_zones.robot"),
         ("examples/pick_and_place.robot", "examples/pick_and_place_zones.robot"))


def simulated_seconds(plan, robot) -> tuple[float, float]:
    """Run length with in-position waits, and the waits' total (s)."""
    from runtime.sim.simulator import SimOptions, simulate

    run = simulate(plan, robot, SimOptions(in_position=True))
    return float(run.time[-1]), sum(w.seconds for w in run.waits)


def blend_figures(plan, robot) -> tuple[float, float, float, float]:
    """(largest distance/zone ratio, largest distance in mm, peak velocity use, peak accel use)."""
    data = collect(plan)
    velocity = np.abs(data.qd) / np.array(robot.max_speeds)
    accel = np.abs(data.qdd) / np.array(robot.max_accels)
    ratio = distance = v_use = a_use = 0.0
    for blend in plan.blends:
        rows = slice(blend.start_tick, blend.end_tick + 1)
        ratio = max(ratio, blend.max_distance / blend.used)
        distance = max(distance, blend.max_distance * 1000)
        v_use = max(v_use, float(velocity[rows].max()))
        a_use = max(a_use, float(accel[rows].max()))
    return ratio, distance, v_use, a_use


def random_programs(robot, count: int, seed: int = 10) -> tuple[int, int, float, float, float]:
    """Random MOVES/MOVEJ programs with random zones (as tests/motion/test_blend.py draws them):
    (programs planned with blends, blends, worst zone ratio, worst sampled acceleration use,
    worst per-period acceleration use: the change of the sampled velocity over one period)."""
    import random

    from runtime.motion.check import check_source

    rng = random.Random(seed)
    planned = blends = 0
    ratio = sampled = per_period = 0.0
    accel = np.array(robot.max_accels)
    for _ in range(count):
        lines = ["MOVEJ XYZPR(350, 0, 200, -90, 0)"]
        for _ in range(rng.randint(2, 5)):
            kind = rng.choice(["MOVES", "MOVEJ", "MOVES"])
            x, y, z = rng.uniform(290, 400), rng.uniform(-100, 100), rng.uniform(150, 260)
            zone = rng.choice(["ZONE FINE"] + [f"ZONE {rng.randint(1, 40)} mm"] * 3)
            lines.append(f"{kind} XYZPR({x:.1f}, {y:.1f}, {z:.1f}, -90, 0) {zone}")
        plan = check_source("\n".join(lines) + "\n", "random.robot", robot).plan
        if plan is None or not plan.blends:
            continue
        planned += 1
        blends += len(plan.blends)
        data = collect(plan)
        ratio = max([ratio] + [b.max_distance / b.used for b in plan.blends])
        sampled = max(sampled, float((np.abs(data.qdd) / accel).max()))
        per_period = max(per_period, float((np.abs(np.diff(data.qd, axis=0)) / plan.period / accel).max()))
    return planned, blends, ratio, sampled, per_period


def main() -> int:
    robot = default_robot()
    worst = 0.0
    for fine_path, zone_path in PAIRS:
        fine = check_file(str(ROOT / fine_path), robot).plan
        zoned_check = check_file(str(ROOT / zone_path), robot)
        zoned = zoned_check.plan
        assert fine is not None and zoned is not None, [d.message for d in zoned_check.diagnostics]
        fine_sim, fine_wait = simulated_seconds(fine, robot)
        zone_sim, zone_wait = simulated_seconds(zoned, robot)
        ratio, distance, v_use, a_use = blend_figures(zoned, robot)
        worst = max(worst, ratio, v_use, a_use)
        saved = sum(b.saved for b in zoned.blends)
        print(f"{Path(fine_path).name} vs {Path(zone_path).name} ({len(zoned.blends)} blends):")
        print(f"  planned:   {fine.duration:7.2f} s stop-everywhere -> {zoned.duration:7.2f} s with zones"
              f"  ({100 * (1 - zoned.duration / fine.duration):.1f} % less; the blends' own "
              f"saving {saved:.2f} s)")
        print(f"  simulated: {fine_sim:7.2f} s ({fine_wait:.2f} s of FINE waits) -> {zone_sim:7.2f} s "
              f"({zone_wait:.2f} s)  ({100 * (1 - zone_sim / fine_sim):.1f} % less)")
        print(f"  blended path: farthest {distance:.2f} mm from its corner, "
              f"{ratio:.3f} of the zone (<= 1)")
        print(f"  joint limits through the blends: velocity {v_use:.3f}, acceleration {a_use:.3f} "
              "of the limit (<= 1)")
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 120
    planned, blends, ratio, sampled, per_period = random_programs(robot, count)
    worst = max(worst, ratio, sampled)
    print(f"{count} random programs with random zones: {planned} planned with {blends} blends; "
          f"farthest {ratio:.3f} of the zone, accelerations at the setpoints {sampled:.3f} of the "
          f"limit, over one period {per_period:.3f}")
    print("PASS" if worst <= 1.0 + 1e-9 else "FAIL: a bound is exceeded")
    return 0 if worst <= 1.0 + 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
