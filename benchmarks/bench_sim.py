"""Real-time factor of the simulated arm at the controller period (simulated s per wall s).

    python benchmarks/bench_sim.py
    python benchmarks/bench_sim.py --outside [--against /path/to/other/checkout] [--rounds N]

Prints: MuJoCo stepping alone (no controller), the controller loop with plain PID and with
feedforward, `simulate` on every example (including setpoint generation), and the PID in plain
Python against numpy for five joints. Goal: >= 100x real time for the whole loop.

--outside: the CPU time `simulate` spends outside `mj_step` on examples/pick_and_place.robot
(PID, PID+FF, PID with the FINE waits), the total less the time inside each `mj_step` call (a
timing wrapper around it, whose own cost, the same in every tree, lands outside; wall time,
medians). The physics
is most of a run and its time the noisiest part on a shared machine: what the simulator adds
to it is measured apart. With --against, this tree and the other checkout are run in turn in
child processes, round after round, and the medians of both are printed side by side.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# (--outside --against runs this file on the other checkout's code: its children import from it)
sys.path.insert(0, os.environ.get("BENCH_SIM_TREE", str(ROOT)))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from kinematics import default_robot  # noqa: E402
from runtime.motion.check import check_file  # noqa: E402
from runtime.sim import ArmSimulator, SimOptions, simulate  # noqa: E402
from runtime.sim.pid import PidBank  # noqa: E402
from timing import CALIBRATION_LOOP, best_of, machine_speed  # noqa: E402  (benchmarks/timing.py)

SIM_SECONDS = 20.0


def physics_only(robot) -> float:
    sim = ArmSimulator(robot)
    sim.reset(robot.home)
    n = round(SIM_SECONDS / sim.period)
    m, d = sim.model, sim.data

    def run():
        for _ in range(n):
            mujoco.mj_step(m, d, nstep=10)
    return SIM_SECONDS / best_of(3, run)


def controller_loop(robot, options) -> float:
    sim = ArmSimulator(robot, options)
    n = round(SIM_SECONDS / sim.period)
    home = list(robot.home)
    t = np.arange(n) * sim.period
    amp = np.radians([20.0, 15.0, 15.0, 30.0, 40.0])
    q = (np.array(home) + amp * np.sin(0.5 * t)[:, None]).tolist()
    qd = (amp * 0.5 * np.cos(0.5 * t)[:, None]).tolist()
    qdd = (-amp * 0.25 * np.sin(0.5 * t)[:, None]).tolist()

    def run():
        sim.reset(home)
        for k in range(n):
            sim.step(q[k], qd[k], qdd[k], 0.075)
    return SIM_SECONDS / best_of(3, run)


def pid_python_vs_numpy(robot) -> tuple[float, float]:
    gains = [j.pid for j in robot.joints]
    bank = PidBank(gains, [12.0] * 5, 0.01)
    bank.reset([0.0] * 5)
    ref, meas = [0.01] * 5, [0.0] * 5
    n = 20000
    kp = np.array([g.kp for g in gains]); ki = np.array([g.ki for g in gains]) * 0.01
    kd = np.array([g.kd for g in gains]); a = np.array([g.derivative_filter / (g.derivative_filter + 0.01) for g in gains])
    state = {"i": np.zeros(5), "d": np.zeros(5), "p": np.zeros(5)}
    r, y = np.array(ref), np.array(meas)

    def numpy_update():
        e = r - y
        state["d"] = a * state["d"] + (1 - a) * (y - state["p"]) * 100.0
        state["p"] = y
        new_i = np.clip(state["i"] + ki * e, -8, 8)
        u = kp * e + new_i - kd * state["d"]
        sat = np.abs(u) > 12
        state["i"] = np.where(sat & (np.sign(u) == np.sign(e)), state["i"], new_i)
        return np.clip(u, -12, 12)

    t_py = best_of(3, lambda: [bank.update(ref, meas) for _ in range(n)]) / n
    t_np = best_of(3, lambda: [numpy_update() for _ in range(n)]) / n
    return t_py * 1e6, t_np * 1e6


OUTSIDE_CASES = (("PID", SimOptions()), ("PID+FF", SimOptions(feedforward=True)),
                 ("PID, FINE waits", SimOptions(in_position=True)))


def outside_mj_step(repeats: int) -> dict[str, tuple[float, float]]:
    """Per case: (median s of `simulate` outside mj_step, median s inside it), wall time."""
    robot = default_robot()
    plan = check_file(str(ROOT / "examples" / "pick_and_place.robot"), robot).plan
    real, inside = mujoco.mj_step, [0.0]
    clock = time.perf_counter  # (process_time is a system call: twice a period would weigh)

    def timed_step(m, d, nstep=1):
        start = clock()
        real(m, d, nstep)
        inside[0] += clock() - start

    out = {}
    mujoco.mj_step = timed_step
    try:
        for label, options in OUTSIDE_CASES:
            simulate(plan, robot, options)
            outside, within = [], []
            for _ in range(repeats):
                inside[0] = 0.0
                start = clock()
                simulate(plan, robot, options)
                total = clock() - start
                outside.append(total - inside[0])
                within.append(inside[0])
            out[label] = (statistics.median(outside), statistics.median(within))
    finally:
        mujoco.mj_step = real
    return out


def outside_against(other: Path | None, rounds: int, repeats: int) -> None:
    trees = [ROOT] + ([other] if other is not None else [])
    results: dict[Path, list[dict]] = {tree: [] for tree in trees}
    for k in range(rounds):
        for tree in trees[::1 if k % 2 == 0 else -1]:
            env = dict(os.environ, PYTHONPATH=str(tree), BENCH_SIM_TREE=str(tree))
            child = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--outside-json",
                                    "--repeats", str(repeats)], env=env, cwd=str(tree),
                                   capture_output=True, text=True, check=True)
            results[tree].append(json.loads(child.stdout.strip().splitlines()[-1]))
    print(f"machine speed: sum(range({CALIBRATION_LOOP:,})) in {machine_speed():.3f} s CPU")
    print(f"simulate on examples/pick_and_place.robot, ms outside mj_step (median of {rounds} rounds "
          f"x {repeats} runs; inside mj_step in brackets):")
    for label, _ in OUTSIDE_CASES:
        cells = []
        for tree in trees:
            outside = statistics.median(r[label][0] for r in results[tree]) * 1e3
            inside = statistics.median(r[label][1] for r in results[tree]) * 1e3
            cells.append(f"{tree}: {outside:6.2f} [{inside:5.1f}]")
        print(f"  {label:16s} " + "   ".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--outside", action="store_true", help="simulate's CPU time outside mj_step")
    parser.add_argument("--against", type=Path, help="with --outside: another checkout, run in turn")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--outside-json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.outside_json:  # a child of --outside: this tree's figures as one JSON line
        print(json.dumps(outside_mj_step(args.repeats)))
        return
    if args.outside:
        outside_against(None if args.against is None else args.against.resolve(), args.rounds, args.repeats)
        return
    robot = default_robot()
    print(f"arm: {robot.name}, controller period {robot.controller_period * 1000:g} ms, "
          f"physics dt 1 ms (10 substeps per period)")
    print(f"MuJoCo stepping alone        : {physics_only(robot):7.0f}x real time")
    print(f"controller + physics, PID    : {controller_loop(robot, SimOptions()):7.0f}x real time")
    print(f"controller + physics, PID+FF : {controller_loop(robot, SimOptions(feedforward=True)):7.0f}x real time")
    py, npy = pid_python_vs_numpy(robot)
    print(f"PID update, 5 joints         : plain Python {py:.1f} us, numpy {npy:.1f} us")
    print("simulate(plan) on the examples (setpoints included):")
    for path in sorted((ROOT / "examples").glob("*.robot")):
        plan = check_file(str(path), robot).plan
        for ff in (False, True):
            t = time.perf_counter()
            run = simulate(plan, robot, SimOptions(feedforward=ff))
            wall = time.perf_counter() - t
            print(f"  {path.stem:16s} {'PID+FF' if ff else 'PID   '} {plan.duration:6.1f} s simulated "
                  f"in {wall:5.2f} s: {plan.duration / wall:5.0f}x real time")
            assert len(run) == plan.ticks + 1


if __name__ == "__main__":
    main()
