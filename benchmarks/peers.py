"""robolang beside its peers, paired: each comparison runs both sides interleaved in one process,
repeated, and prints project, peer, ratio (median) and the spread (min-max of the per-repeat
ratios), so the figures come from the same minutes of a noisy shared machine.

Run: python benchmarks/peers.py [--repeats N] [--lines 1000,10000,100000] [--skip-scaling]
                                [--only sim,movej,timing,parse,ik,setpoints,export,cold,scaling]
(It also runs in a checkout from before issue 17, copied there, for the "before" figures: rows
that need the newer internals are left out.)
Peers are the optional `[bench]` extra (pip install -e .[bench]: ruckig, toppra, numba,
roboticstoolbox-python); a missing one is named and its row skipped. Times are CPU seconds of
this process (time.process_time: other helpers' load on the machine counts less than in wall
time); the scaling rows run `robolang` in a subprocess and print its wall time, CPU time and
peak RSS (os.wait4). Goals from issue 17 are printed next to the ratios. This process's memory
allocator and BLAS threads are set as `robolang`'s batch commands set theirs
(runtime/cli/process.py): without it, a run's allocator state decided whether each setpoint
stream pass came with ~400 fresh page faults (3.8 against 5.3 M/s, the same code).
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

try:  # this process set as robolang's batch commands set theirs (both sides of every pair share it)
    from runtime.cli.process import tune_for
    tune_for("run")
except ImportError:  # (a checkout from before runtime/cli/process.py)
    pass

import numpy as np  # noqa: E402

from bench_check import generate  # noqa: E402  (benchmarks/bench_check.py: the program generator)
from bench_path_timing import AMAX, VMAX, problem_from_spline, random_path  # noqa: E402
from timing import CALIBRATION_LOOP, machine_speed  # noqa: E402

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
    """`simulate` (setpoints, PID, encoders, feedforward; and with the in-position waits at FINE
    stops, as `robolang run` runs it) against bare `mj_step` of the same model driven by the
    same voltages (recovered from the run's torques), same periods. The bare
    side does the least a Python controller must: set ctrl from an array row, step (the lookups
    hoisted out of the loop)."""
    import mujoco

    from kinematics import default_robot
    from runtime.motion.check import check_file
    from runtime.motion.setpoints import collect
    from runtime.sim import ArmSimulator, SimOptions, simulate

    robot = default_robot()
    plan = check_file(str(ROOT / "examples" / "pick_and_place.robot"), robot).plan
    # (feedforward, in-position waits at FINE stops: what `robolang run` does by default)
    for ff, waits in ((False, False), (True, False), (False, True)):
        options = SimOptions(feedforward=ff, in_position=waits)
        run = simulate(plan, robot, options)
        sim = ArmSimulator(robot, options)
        gain, emf = np.array(sim._gain), np.array(sim._emf)
        volts = (run.torque[1:] + emf * np.diff(run.q, axis=0) / sim.period) / gain

        def bare():
            sim.reset(run.q_ref[0])
            m, d, ctrl, step, nstep = sim.model, sim.data, sim.data.ctrl, mujoco.mj_step, sim._substeps
            for v in volts:
                ctrl[:] = v
                step(m, d, nstep)

        label = ("PID+FF" if ff else "PID") + (", FINE waits" if waits else "")
        goal = f"(speed fraction; goal >= {0.8 if ff else 0.9})"
        t_ours, t_peer, ratios = paired(lambda: simulate(plan, robot, options), bare, repeats)
        row(f"simulate {label} vs bare mj_step", f"{t_ours * 1e3:.0f} ms", f"{t_peer * 1e3:.0f} ms",
            [1.0 / r for r in ratios], goal)
        if waits:  # the waits' periods have no setpoints to drive the loop alone with
            continue
        # the control loop alone: the same periods without compiling the model and without
        # generating the setpoints (feedforward volts computed beforehand, as simulate does per
        # block); `_follow` in a tree from before issue 17 (run for the "before" figures)
        control = getattr(sim, "_run", None) or getattr(sim, "_follow", None)
        if control is None:
            continue
        sp = collect(plan)
        refs = sp.q.tolist()[:-1]
        ffs = sim._ff.volts_block(sp.q, sp.qd, sp.qdd)[:-1] if ff else None

        def loop():
            sim.reset(sp.q[0], sp.gripper[0])
            control(refs, ffs)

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


def setpoint_rows(repeats: int) -> None:
    """MOVES setpoints per second (goal >= 3 M/s): the 60 random MOVES of bench_trajectory.py,
    sampled as the setpoint stream does (`iter_blocks`, the path motions of a window batched),
    and motion by motion (`at` per move). No peer: CPU time of one pass (about 5 ms), the two
    interleaved, best and median of at least 30 passes (one pass is short enough for another
    process's burst to cover it)."""
    from bench_trajectory import program

    from kinematics import default_robot
    from runtime.motion.check import check_source
    from runtime.motion.setpoints import iter_blocks

    plan = check_source(program("MOVES", 60), "moves.robot", default_robot()).plan
    segments = [s for s in plan.segments if type(s.instruction).__name__ == "MoveS" and s.ticks]
    count = sum(s.ticks for s in segments)
    total = plan.ticks + 1

    def each():
        for segment in segments:
            segment.motion.at(np.arange(1, segment.ticks + 1) * plan.period)

    def stream():
        return sum(len(b) for b in iter_blocks(plan))

    each(), stream()  # the motions' tables are built on first use, as in a dry run
    streams, alones = [], []
    for _ in range(max(repeats, 30)):
        streams.append(total / cpu(stream) / 1e6)
        alones.append(count / cpu(each) / 1e6)
    print(f"MOVES setpoints, {len(segments)} moves: stream (iter_blocks) {max(streams):.2f} M/s "
          f"(median {statistics.median(streams):.2f}), motion by motion {max(alones):.2f} M/s "
          f"(median {statistics.median(alones):.2f})  (no peer; goal >= 3 M/s; load {os.getloadavg()[0]:.1f})")


def export_rows(repeats: int) -> None:
    """Each export format of a one-hour program, against numpy writing the same arrays."""
    from kinematics import default_robot
    from runtime.export import WRITERS
    from runtime.motion.check import check_source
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


def _numba_ik(solver, consts):
    """The four-branch algorithm of kinematics/inverse.py (`candidates` + `_solve_block`'s wrap,
    limit test and nearest-seed choice), one pose at a time, compiled by numba: the peer of the
    numpy batch (joints, ok, branch; the failure explanation, not needed for reachable poses,
    is left out)."""
    import math

    from numba import njit

    axis_eps, reach_eps, elbow_snap, limit_eps = consts
    d1, a1, a2, a3, d5 = solver.d1, solver.a1, solver.a2, solver.a3, solver.d5
    lower, upper, full = np.array(solver.lower), np.array(solver.upper), np.array(solver.full_turn)
    two_pi = 2.0 * math.pi
    reach_tol = reach_eps * (a2 + a3)

    @njit
    def solve(positions, pitch, roll, seed, joints, ok, branch):
        raw = np.empty((4, 5))
        reach = np.empty(2, dtype=np.bool_)
        for i in range(positions.shape[0]):
            x, y, z, p, r = positions[i, 0], positions[i, 1], positions[i, 2], pitch[i], roll[i]
            finite = (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)
                      and math.isfinite(p) and math.isfinite(r))
            if not finite:
                x = y = z = p = r = 0.0
            rho = math.hypot(x, y)
            base = seed[i, 0] if rho < axis_eps else math.atan2(y, x)
            cp, sp = math.cos(p), math.sin(p)
            zw = z - d1 - d5 * sp
            for b in range(2):
                xw = (rho - a1 - d5 * cp) if b == 0 else (-rho - a1 + d5 * cp)
                dist = math.hypot(xw, zw)
                reach[b] = max(dist - (a2 + a3), abs(a2 - a3) - dist) <= reach_tol
                c3 = min(max((dist * dist - (a2 * a2 + a3 * a3)) / (2.0 * a2 * a3), -1.0), 1.0)
                if math.isnan(c3):
                    c3 = 1.0
                if abs(c3) > 1.0 - elbow_snap:
                    c3 = 1.0 if c3 > 0 else -1.0
                q3 = math.acos(c3)
                shoulder = math.atan2(zw, xw)
                k = math.atan2(a3 * math.sin(q3), a2 + a3 * c3)
                plane = p if b == 0 else math.pi - p
                for c, sign in ((2 * b, -1.0), (2 * b + 1, 1.0)):  # elbow up (q3 < 0), down
                    raw[c, 0] = base + math.pi if b else base
                    raw[c, 4] = r + math.pi if b else r
                    raw[c, 1] = shoulder - sign * k
                    raw[c, 2] = sign * q3
                    raw[c, 3] = plane - raw[c, 1] - sign * q3
            best, best_d = -1, math.inf
            for c in range(4):
                valid = reach[c // 2]
                d = 0.0
                for j in range(5):
                    lo, hi = lower[j], upper[j]
                    centre = seed[i, j] if full[j] else 0.5 * (lo + hi)
                    w = raw[c, j] - two_pi * np.rint((raw[c, j] - centre) * (1.0 / two_pi))
                    if full[j]:
                        if w > hi + limit_eps:
                            w -= two_pi
                        if w < lo - limit_eps:
                            w += two_pi
                    valid = valid and lo - limit_eps <= w <= hi + limit_eps
                    w = min(max(w, lo), hi)
                    raw[c, j] = w
                    d += (w - seed[i, j]) ** 2
                if valid and d < best_d:
                    best, best_d = c, d
            ok[i] = best >= 0 and finite
            branch[i] = best if ok[i] else -1
            for j in range(5):
                joints[i, j] = raw[best, j] if ok[i] else seed[i, j]

    return solve


IK_LM_TOL = 1e-12  # ik_LM's E = e^T W e / 2 < tol; its default 1e-6 leaves the tip ~1 mm off


def _rtb_arm(robot):
    """The arm as a Robotics Toolbox ETS (base turn, three pitch joints, roll): its FK equals
    kinematics.forward (checked before timing)."""
    import roboticstoolbox as rtb
    from roboticstoolbox import ET

    g = robot.geometry
    arm = rtb.Robot(ET.tz(g.d1) * ET.Rz() * ET.tx(g.a1) * ET.Ry(flip=True) * ET.tx(g.a2)
                    * ET.Ry(flip=True) * ET.tx(g.a3) * ET.Ry(flip=True) * ET.tx(g.d5) * ET.Rx(),
                    name="scorbot-er-v-plus")
    arm.qlim = np.array([robot.lower, robot.upper])
    return arm


def ik_rows(repeats: int) -> None:
    """Batched IK (`solve_batch`) against a numba build of the same algorithm on 200,000 random
    reachable poses, and against RTB's `ik_LM` per pose; MOVES expansion (line, SLERP, projection,
    IK along the path: runtime.motion.follow's steps) against RTB's `ctraj` + `ik_LM` from the previous
    sample, same 301 samples."""
    import kinematics.inverse as inv
    from kinematics import Solver, default_robot, forward, solve_batch

    robot = default_robot()
    solver = Solver.from_model(robot)
    rng = np.random.default_rng(0)
    n = 200_000
    poses = forward(robot.geometry, rng.uniform(robot.lower, robot.upper, (n, 5)))
    positions, pitch, roll = np.ascontiguousarray(poses.positions), poses.pitch, poses.roll
    home = np.array(robot.home, dtype=float)

    def ours():
        solve_batch(solver, positions, pitch, roll, home)

    if not missing("numba"):
        solve = _numba_ik(solver, (inv.AXIS_EPS, inv.REACH_EPS, inv.ELBOW_SNAP, inv.LIMIT_EPS))
        seeds = np.broadcast_to(home, (n, 5))
        joints, ok, branch = np.empty((n, 5)), np.empty(n, dtype=bool), np.empty(n, dtype=np.int8)
        start = time.perf_counter()
        solve(positions, pitch, roll, seeds, joints, ok, branch)  # compiles
        compile_s = time.perf_counter() - start
        ref = solve_batch(solver, positions, pitch, roll, home)
        same = (np.abs(ref.joints - joints).max() <= 1e-12 and np.array_equal(ref.ok, ok)
                and np.array_equal(ref.branch, branch))
        t_ours, t_peer, ratios = paired(ours, lambda: solve(positions, pitch, roll, seeds, joints, ok, branch),
                                        repeats)
        row("batched IK vs numba, same algo", f"{n / t_ours / 1e6:.2f} M/s", f"{n / t_peer / 1e6:.2f} M/s",
            [1.0 / r for r in ratios], "(speed fraction; goal >= 0.9)")
        imported = min(run_child(["-c", "import numba"])[0] for _ in range(3))
        print(f"  numba: results {'equal to 1e-12' if same else 'DIFFERENT'}; a fresh process imports "
              f"numba in {imported:.2f} s wall and compiles this kernel in {compile_s:.2f} s (no cache)")

    if missing("roboticstoolbox"):
        return
    arm = _rtb_arm(robot)
    m = 300
    frames = np.tile(np.eye(4), (m, 1, 1))
    frames[:, :3, :3], frames[:, :3, 3] = poses.rotations[:m], poses.positions[:m]
    check = rng.uniform(robot.lower, robot.upper, 5)
    fk = arm.fkine(check).A
    mine = forward(robot.geometry, check)
    assert np.abs(fk[:3, 3] - mine.positions[0]).max() < 1e-12 and np.abs(fk[:3, :3] - mine.rotations[0]).max() < 1e-12
    few = (positions[:m], pitch[:m], roll[:m])
    solutions = []

    def peer():
        solutions[:] = [arm.ik_LM(frames[i], q0=home, tol=IK_LM_TOL) for i in range(m)]

    t_ours, t_peer, ratios = paired(lambda: solve_batch(solver, *few, home), peer, repeats)
    tips = forward(robot.geometry, np.array([s.q for s in solutions])).positions
    miss = np.linalg.norm(tips - positions[:m], axis=1)
    within = np.mean(miss < 1e-4)
    row(f"batched IK ({m}) vs RTB ik_LM/pose", f"{t_ours / m * 1e6:.2f} us", f"{t_peer / m * 1e6:.1f} us",
        [1.0 / r for r in ratios], "(speed factor per pose)")
    print(f"  ik_LM: success {np.mean([s.success for s in solutions]):.0%} by its own test, "
          f"tip within 0.1 mm {within:.0%} (median miss {np.median(miss) * 1e3:.2f} mm); ours solved {solve_batch(solver, *few, home).ok.mean():.0%} exactly")
    moves_rows(robot, arm, repeats)


def ours_positions(solution, pose, goal, u) -> np.ndarray:
    return pose.positions[0] + u[:, None] * (goal - pose.positions[0])


def moves_rows(robot, arm, repeats: int) -> None:
    """A 300 mm MOVES at 1 mm per sample: our expansion vs RTB ctraj + ik_LM (tolerance 1e-12,
    a residual near ours; its default 1e-6 leaves the tip up to a millimetre off)."""
    from roboticstoolbox import ctraj
    from spatialmath import SE3

    from kinematics import Arm, cartesian_path, project, solve_path

    kin = Arm.from_model(robot)
    start = np.array(robot.home, dtype=float)
    pose = kin.forward(start)
    # out along the arm's plane and down: the start frame stays reachable all the way (a 5-DOF
    # arm cannot keep a frame across the plane), so ik_LM has a solution at every sample
    radial = np.array([math.cos(start[0]), math.sin(start[0]), 0.0])
    goal = pose.positions[0] + 0.24 * radial + np.array([0.0, 0.0, -0.18])
    samples = 301
    u = np.linspace(0.0, 1.0, samples)

    def ours():
        path = cartesian_path.line(pose.positions[0], goal, pose.rotations[0], pose.rotations[0])
        positions, rotations = path.positions(u), path.rotations(u)
        projection = project(positions, rotations, start[0])
        mid = path.positions(0.5 * (u[:-1] + u[1:]))
        return solve_path(kin.solver, robot.geometry, positions, projection.pitch, projection.roll, mid,
                          start, projection.azimuth)

    t0 = np.eye(4)
    t0[:3, :3], t0[:3, 3] = pose.rotations[0], pose.positions[0]
    t1 = t0.copy()
    t1[:3, 3] = goal
    joints, targets = [], []

    def peer():
        q = start
        joints.clear()
        targets.clear()
        for frame in ctraj(SE3(t0, check=False), SE3(t1, check=False), samples):  # its own s(t)
            targets.append(frame.t)
            q = arm.ik_LM(frame.A, q0=q, tol=IK_LM_TOL).q
            joints.append(q)

    solution = ours()
    t_ours, t_peer, ratios = paired(ours, peer, repeats)
    row(f"MOVES 300 mm ({samples} samples) vs ctraj+ik_LM", f"{t_ours * 1e3:.2f} ms", f"{t_peer * 1e3:.1f} ms",
        [1.0 / r for r in ratios], "(speed factor)")
    ours_miss = np.linalg.norm(kin.tip(solution.joints) - ours_positions(solution, pose, goal, u), axis=1).max()
    miss = np.linalg.norm(kin.tip(np.array(joints)) - np.array(targets), axis=1).max()
    print(f"  tips off their path samples: ours {ours_miss * 1e3:.1e} mm, RTB {miss * 1e3:.1e} mm")


# Runs the command and prints its wall time, CPU time, peak RSS (KB), exit code and minor page
# faults (fresh pages from the kernel: runtime/cli/process.py keeps freed memory). A small
# launcher, so the child's peak RSS is its own: a child forked from this big process would count
# the parent's pages it held until exec.
_LAUNCHER = """import os, subprocess, sys, time
start = time.perf_counter()
child = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
_, status, usage = os.wait4(child.pid, 0)
print(time.perf_counter() - start, usage.ru_utime + usage.ru_stime, usage.ru_maxrss,
      os.waitstatus_to_exitcode(status), usage.ru_minflt)
"""


def run_child(args: list[str], env: dict | None = None) -> tuple[float, float, float, int, int]:
    """(wall s, CPU s, peak RSS MB, exit code, minor page faults) of one `python ...` run."""
    out = subprocess.run([sys.executable, "-c", _LAUNCHER, sys.executable, *args], cwd=ROOT, env=env,
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1]), float(out[2]) / 1024, int(out[3]), int(out[4])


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


# Two 400 mm MOVES (1,600 grid segments each) appended to a generated program: with every path
# padded to the longest one, they alone multiplied the path timing's memory.
LONG_MOVES = "MOVES XYZPR(250, -200, 150, -90, 0)\nMOVES XYZPR(250, 200, 150, -90, 0)\n"


def scaling_rows(line_counts: list[int]) -> None:
    """`robolang check` and `dryrun` on programs of bench_check.generate (seed 0), one run each;
    then the 10,000-line one with LONG_MOVES appended. (The 100,000-line program runs past the
    8-hour limit, E053: its dryrun stops after the check and the path timing.)"""
    print("scaling (program: benchmarks/bench_check.py generate(lines, seed=0)); one subprocess each:")
    cases = [(f"{lines:>7,} lines", generate(lines), lines) for lines in line_counts]
    cases.append(("10,000 + 2x400 mm MOVES", generate(10_000) + LONG_MOVES, 10_002))
    with tempfile.TemporaryDirectory() as tmp:
        # byte-compiled, as an installed robolang runs (whatever PYTHONDONTWRITEBYTECODE says)
        compiled = dict(os.environ, PYTHONPYCACHEPREFIX=str(Path(tmp) / "bytecode"))
        compiled.pop("PYTHONDONTWRITEBYTECODE", None)
        run_child(["-m", "runtime.cli.main", "dryrun", str(ROOT / "examples" / "pick_and_place.robot")], compiled)
        for k, (label, text, lines) in enumerate(cases):
            path = Path(tmp) / f"gen{k}.robot"
            path.write_text(text, encoding="utf-8")
            for command in ("check", "dryrun"):
                wall, cpu_s, rss, code, faults = run_child(["-m", "runtime.cli.main", command, str(path)], compiled)
                print(f"  {command:6s} {label}: wall {wall:7.2f} s, CPU {cpu_s:7.2f} s, "
                      f"{wall / lines * 1e3:6.3f} ms/line, peak RSS {rss:7.0f} MB, "
                      f"{faults:,} page faults, exit {code}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--lines", default="1000,10000,100000", help="program sizes for the scaling rows")
    parser.add_argument("--skip-scaling", action="store_true")
    parser.add_argument("--only", help="comma-separated groups to run (default: all)")
    args = parser.parse_args()
    only = set(args.only.split(",")) if args.only else None

    def run(group: str) -> bool:
        return only is None or group in only

    print(f"machine speed: sum(range({CALIBRATION_LOOP:,})) in {machine_speed():.3f} s CPU "
          f"(absolute times scale with it); load average {os.getloadavg()[0]:.2f}")
    print(f"{'comparison':34s} {'robolang':>14s} {'peer':>14s}  {'ratio':>7s} [spread]")
    for group, rows in (("sim", simulation_rows), ("movej", movej_rows), ("timing", path_timing_rows),
                        ("parse", parse_rows)):
        if run(group):
            rows(args.repeats)
    if run("ik"):
        ik_rows(args.repeats)
    if run("setpoints"):
        setpoint_rows(args.repeats)
    if run("export"):
        export_rows(args.repeats)
    if run("cold"):
        cold_check_rows(args.repeats)
    if run("scaling") and not args.skip_scaling:
        scaling_rows([int(x) for x in args.lines.split(",")])


if __name__ == "__main__":
    main()
