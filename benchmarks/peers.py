"""robolang beside its peers, paired: each comparison runs both sides interleaved in one process,
repeated, and prints project, peer, ratio (median) and the spread (min-max of the per-repeat
ratios), so the figures come from the same minutes of a noisy shared machine.

Run: python benchmarks/peers.py [--repeats N] [--lines 1000,10000,100000] [--skip-scaling]
(It also runs in a checkout from before issue 17, copied there, for the "before" figures: rows
that need the newer internals are left out.)
Peers are the optional `[bench]` extra (pip install -e .[bench]: ruckig, toppra, numba,
roboticstoolbox-python); a missing one is named and its row skipped. Times are CPU seconds of
this process (time.process_time: other helpers' load on the machine counts less than in wall
time); the scaling rows run `robolang` in a subprocess and print its wall time, CPU time and
peak RSS (os.wait4). Goals from issue 17 are printed next to the ratios.
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from bench_check import generate  # noqa: E402  (benchmarks/bench_check.py: the program generator)
from bench_path_timing import AMAX, VMAX, problem_from_spline, random_path  # noqa: E402

# A one-hour program (3,493 s of setpoints at 10 ms: 349,309 rows) for the export rows.
HOUR_PROGRAM = """SPEED 30
POS a = XYZPR(300, -150, 100, -90, 0)
POS b = XYZPR(330, 120, 250, -90, 0)
REPEAT 150
  MOVEJ a
  MOVES b
  OPEN
  MOVEJ JOINTS(10, 100, -80, -80, 20)
  CLOSE
  DELAY 2
END
"""


def cpu(fn) -> float:
    start = time.process_time()
    fn()
    return time.process_time() - start


def paired(ours, peer, repeats: int) -> tuple[float, float, list[float]]:
    """(best ours, best peer, per-repeat ratios ours/peer), the two run alternately."""
    t_ours, t_peer, ratios = [], [], []
    for r in range(repeats):
        if r % 2:
            b, a = cpu(peer), cpu(ours)
        else:
            a, b = cpu(ours), cpu(peer)
        t_ours.append(a)
        t_peer.append(b)
        ratios.append(a / b)
    return min(t_ours), min(t_peer), ratios


def row(label: str, ours: str, peer: str, ratios: list[float], goal: str) -> None:
    spread = f"{min(ratios):.2f}-{max(ratios):.2f}"
    print(f"{label:34s} {ours:>14s} {peer:>14s}  {statistics.median(ratios):6.2f}x [{spread}]  {goal}")


def missing(name: str) -> bool:
    if importlib.util.find_spec(name) is None:
        print(f"{name} is not installed (pip install -e .[bench]): its rows are skipped")
        return True
    return False


def simulation_rows(repeats: int) -> None:
    """`simulate` (setpoints, PID, encoders, feedforward) against bare `mj_step` of the same
    model driven by the same voltages (recovered from the run's torques), same periods."""
    import mujoco

    from kinematics import default_robot
    from runtime.pipeline import check_file
    from runtime.motion.setpoints import collect
    from runtime.sim import ArmSimulator, SimOptions, simulate

    robot = default_robot()
    plan = check_file(str(ROOT / "examples" / "pick_and_place.robot"), robot).plan
    for ff in (False, True):
        options = SimOptions(feedforward=ff)
        run = simulate(plan, robot, options)
        sim = ArmSimulator(robot, options)
        gain, emf = np.array(sim._gain), np.array(sim._emf)
        volts = (run.torque[1:] + emf * np.diff(run.q, axis=0) / sim.period) / gain

        def bare():
            sim.reset(run.q_ref[0])
            m, d = sim.model, sim.data
            for v in volts:
                d.ctrl[:] = v
                mujoco.mj_step(m, d, nstep=sim._substeps)

        label = "PID+FF" if ff else "PID"
        goal = f"(speed fraction; goal >= {0.8 if ff else 0.9})"
        t_ours, t_peer, ratios = paired(lambda: simulate(plan, robot, options), bare, repeats)
        row(f"simulate {label} vs bare mj_step", f"{t_ours * 1e3:.0f} ms", f"{t_peer * 1e3:.0f} ms",
            [1.0 / r for r in ratios], goal)
        if not hasattr(sim, "_follow"):  # a tree from before issue 17 (run for the "before" figures)
            continue
        # the control loop alone: the same periods without compiling the model and without
        # generating the setpoints (feedforward volts computed beforehand, as simulate does per block)
        sp = collect(plan)
        refs = sp.q.tolist()[:-1]
        ffs = sim._ff.volts_block(sp.q, sp.qd, sp.qdd)[:-1] if ff else None

        def loop():
            sim.reset(sp.q[0], sp.gripper[0])
            sim._follow(refs, ffs)

        t_ours, t_peer, ratios = paired(loop, bare, repeats)
        row(f"  control loop only, {label}", f"{t_ours * 1e3:.0f} ms", f"{t_peer * 1e3:.0f} ms",
            [1.0 / r for r in ratios], goal)


def movej_rows(repeats: int) -> None:
    """MOVEJ planning (`plan_joint_move`) against Ruckig's `calculate` (jerk-limited, jerk =
    100 x acceleration per second) on the same 200 random rest-to-rest 5-joint moves."""
    if missing("ruckig"):
        return
    from ruckig import InputParameter, Ruckig, Trajectory

    from runtime.motion.profiles import JointMoveProblem, plan_joint_move

    rng = np.random.default_rng(17)
    moves = [(tuple(rng.uniform(-2, 2, 5).tolist()), tuple(rng.uniform(-2, 2, 5).tolist())) for _ in range(200)]
    problems = [JointMoveProblem(a, b, tuple(VMAX.tolist()), tuple(AMAX.tolist())) for a, b in moves]
    otg, trajectory = Ruckig(5), Trajectory(5)
    inputs = []
    for a, b in moves:
        inp = InputParameter(5)
        inp.current_position, inp.target_position = list(a), list(b)
        inp.max_velocity, inp.max_acceleration = VMAX.tolist(), AMAX.tolist()
        inp.max_jerk = (100 * AMAX).tolist()
        inputs.append(inp)
    reps = 20

    def ours():
        for _ in range(reps):
            for p in problems:
                plan_joint_move(p)

    def peer():
        for _ in range(reps):
            for inp in inputs:
                otg.calculate(inp, trajectory)

    t_ours, t_peer, ratios = paired(ours, peer, repeats)
    n = reps * len(moves)
    row("MOVEJ plan vs Ruckig calculate", f"{t_ours / n * 1e6:.1f} us", f"{t_peer / n * 1e6:.1f} us", ratios,
        "(time ratio; goal <= 3)")


def path_timing_rows(repeats: int) -> None:
    """Path timing (`plan_path_timing`) against TOPP-RA on the same spline, grid and limits."""
    if missing("toppra"):
        return
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    from runtime.motion.path_timing import plan_path_timing

    toppra.setup_logging("WARNING")
    s, q = random_path(np.random.default_rng(20180204), 1000)
    p = problem_from_spline(s, q)
    path = toppra.SplineInterpolator(s, q)
    cons = [constraint.JointVelocityConstraint(np.column_stack([-VMAX, VMAX])),
            constraint.JointAccelerationConstraint(np.column_stack([-AMAX, AMAX]))]

    def peer():
        algo.TOPPRA(cons, path, gridpoints=s, parametrizer="ParametrizeConstAccel").compute_trajectory(0, 0)

    t_ours, t_peer, ratios = paired(lambda: plan_path_timing(p), peer, repeats)
    row("path timing (1000 pts) vs TOPP-RA", f"{t_ours * 1e3:.1f} ms", f"{t_peer * 1e3:.1f} ms", ratios,
        "(time ratio)")


def parse_rows(repeats: int) -> None:
    """Parsing a generated 10,000-line program against bare Lark LALR (tree only)."""
    from importlib import resources

    from lark import Lark

    from lang.parser import parse
    from lang.source import SourceFile

    text = generate(10_000)
    bare = Lark(resources.files("lang").joinpath("grammar.lark").read_text(encoding="utf-8"), parser="lalr")
    source = SourceFile.from_text("bench.robot", text)
    parse(source)
    t_ours, t_peer, ratios = paired(lambda: parse(source), lambda: bare.parse(text + "\n"), repeats)
    row("parse 10k lines vs bare Lark", f"{t_ours * 1e3:.0f} ms", f"{t_peer * 1e3:.0f} ms", ratios,
        "(time ratio; goal <= 1.1)")


def export_rows(repeats: int) -> None:
    """Each export format of a one-hour program, against numpy writing the same arrays."""
    from kinematics import default_robot
    from runtime.export import WRITERS
    from runtime.pipeline import check_source
    from runtime.motion.setpoints import collect

    checked = check_source(HOUR_PROGRAM, "hour.robot", default_robot())
    plan, program = checked.plan, checked.result.program
    data = collect(plan)
    table = np.column_stack((data.time, data.instruction, data.q, data.qd, data.qdd, data.gripper))
    print(f"exports of a {plan.duration:.0f} s program ({len(data):,} setpoints):")
    peers = {"csv": ("np.savetxt %.12g", lambda: np.savetxt(io.StringIO(), table, fmt="%.12g", delimiter=",")),
             "npz": ("np.savez_compressed", lambda: np.savez_compressed(
                 io.BytesIO(), time=data.time, q=data.q, qd=data.qd, qdd=data.qdd, gripper=data.gripper))}
    for fmt in ("csv", "json", "ros", "npz"):
        def ours():
            WRITERS[fmt](io.BytesIO() if fmt == "npz" else io.StringIO(), plan, program)
        if fmt in peers:
            name, peer = peers[fmt]
            t_ours, t_peer, ratios = paired(ours, peer, max(2, repeats // 2))
            row(f"  {fmt} vs {name}", f"{t_ours:.2f} s", f"{t_peer:.2f} s", ratios, "(goal: well under 1 s)")
        else:
            t = min(cpu(ours) for _ in range(max(2, repeats // 2)))
            print(f"  {fmt:32s} {t:12.2f} s   (no peer; goal: well under 1 s)")
    buffers = {}
    import inspect

    from runtime.npz import write_npz
    if "level" not in inspect.signature(write_npz).parameters:  # a tree from before issue 17
        return
    arrays = {"time": data.time, "q": data.q, "qd": data.qd, "qdd": data.qdd, "gripper": data.gripper}
    for level in (1, 6):
        buffers[level] = io.BytesIO()
        t = min(cpu(lambda: write_npz(io.BytesIO(), arrays, level)) for _ in range(2))
        write_npz(buffers[level], arrays, level)
        print(f"  npz deflate level {level}: {t:.2f} s, {len(buffers[level].getvalue()) / 1e6:.2f} MB")


# Runs the command and prints its wall time, CPU time, peak RSS (KB) and exit code. A small
# launcher, so the child's peak RSS is its own: a child forked from this big process would count
# the parent's pages it held until exec.
_LAUNCHER = """import os, subprocess, sys, time
start = time.perf_counter()
child = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
_, status, usage = os.wait4(child.pid, 0)
print(time.perf_counter() - start, usage.ru_utime + usage.ru_stime, usage.ru_maxrss,
      os.waitstatus_to_exitcode(status))
"""


def run_child(args: list[str], env: dict | None = None) -> tuple[float, float, float, int]:
    """(wall s, CPU s, peak RSS MB, exit code) of one `python ...` run."""
    out = subprocess.run([sys.executable, "-c", _LAUNCHER, sys.executable, *args], cwd=ROOT, env=env,
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1]), float(out[2]) / 1024, int(out[3])


def cold_check_rows(repeats: int) -> None:
    """Cold `robolang check` of a small file, with byte-compiled modules (as after an install;
    a private PYTHONPYCACHEPREFIX) and without (PYTHONDONTWRITEBYTECODE, no cache), against
    the floor: a process that only imports numpy and lark."""
    small = str(ROOT / "examples" / "pick_and_place.robot")
    with tempfile.TemporaryDirectory() as cache:
        compiled = dict(os.environ, PYTHONPYCACHEPREFIX=cache)
        compiled.pop("PYTHONDONTWRITEBYTECODE", None)
        plain = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")  # site-packages keep their bytecode
        plain.pop("PYTHONPYCACHEPREFIX", None)
        check = ["-m", "runtime.cli.main", "check", small]
        floor = ["-c", "import numpy, lark"]
        run_child(check, compiled)  # fill the bytecode cache
        for label, env in (("bytecode cached", compiled), ("robolang uncompiled", plain)):
            ours = [run_child(check, env) for _ in range(repeats)]
            base = [run_child(floor, env) for _ in range(repeats)]
            print(f"cold check, {label:16s} wall {min(o[0] for o in ours):.3f} s, CPU {min(o[1] for o in ours):.3f} s"
                  f"; import numpy+lark only: wall {min(b[0] for b in base):.3f} s, CPU {min(b[1] for b in base):.3f} s"
                  "  (goal < 0.3 s)")


def scaling_rows(line_counts: list[int]) -> None:
    """`robolang check` and `dryrun` on programs of bench_check.generate (seed 0), one run each."""
    print("scaling (program: benchmarks/bench_check.py generate(lines, seed=0)); one subprocess each:")
    with tempfile.TemporaryDirectory() as tmp:
        for lines in line_counts:
            path = Path(tmp) / f"gen{lines}.robot"
            path.write_text(generate(lines), encoding="utf-8")
            for command in ("check", "dryrun"):
                wall, cpu_s, rss, code = run_child(["-m", "runtime.cli.main", command, str(path)])
                print(f"  {command:6s} {lines:>7,} lines: wall {wall:7.2f} s, CPU {cpu_s:7.2f} s, "
                      f"{wall / lines * 1e3:6.3f} ms/line, peak RSS {rss:7.0f} MB, exit {code}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--lines", default="1000,10000,100000", help="program sizes for the scaling rows")
    parser.add_argument("--skip-scaling", action="store_true")
    args = parser.parse_args()
    print(f"{'comparison':34s} {'robolang':>14s} {'peer':>14s}  {'ratio':>7s} [spread]")
    simulation_rows(args.repeats)
    movej_rows(args.repeats)
    path_timing_rows(args.repeats)
    parse_rows(args.repeats)
    for name, why in (("roboticstoolbox", "batched IK vs RTB ik_LM, MOVES vs RTB ctraj + IK"),
                      ("numba", "batched IK vs a numba build of the same four-branch algorithm")):
        if not missing(name):
            print(f"not in this script yet: {why} (see benchmarks/bench_kinematics.py, bench_trajectory.py)")
    export_rows(args.repeats)
    cold_check_rows(args.repeats)
    if not args.skip_scaling:
        scaling_rows([int(x) for x in args.lines.split(",")])


if __name__ == "__main__":
    main()
