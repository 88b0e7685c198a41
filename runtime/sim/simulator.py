"""The simulated arm: MuJoCo physics, DC motors through their gears, a PID per joint.

One `step` is one controller period (robot.controller_period, 10 ms on the SCORBOT): the
controller reads the encoders, computes a voltage per motor (PID, plus model feedforward if
asked), and holds it (zero-order hold) while MuJoCo integrates `period / physics_dt` physics
steps. The motors are MuJoCo actuators whose control is the voltage (see `mjcf.py`), so the
torque-speed line — the torque limit at every speed — is applied at every physics step, not
once per period.

Timing: `step(ref_k)` runs from t_k to t_{k+1} with the error ref_k − q(t_k) and returns the
state at t_{k+1}. `simulate` pairs setpoint k with the measured state at t_k, so q[k] and
q_ref[k] in the `RunResult` are compared at the same instant.

The program starts with the arm at rest at the first setpoint and the PID integrators at zero,
as on power-up: without feedforward the arm first sags a little under gravity until the integral
catches up. The gripper is a rate-limited first-order follow of its setpoint (no fingers are
simulated; their mass is in the last link).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from runtime.arm_state import ArmState

from .control_loop import compile_loop, gains_row
from .feedforward import Feedforward
from .mjcf import load_model, simulated_joints
from .pid import PidBank

if TYPE_CHECKING:
    from kinematics.robot import RobotModel
    from runtime.run_result import RunResult

GRIPPER_TIME_CONSTANT = 0.02  # s: finger lag behind its (already ramped) setpoint; chosen
PROGRESS_EVERY = 5000  # samples between progress callbacks


@dataclass(frozen=True)
class SimOptions:
    gravity: bool = True
    feedforward: bool = False
    quantize: bool = True
    physics_dt: float = 0.001
    anti_windup: bool = True  # off only to show what it prevents (tests)
    #: FINE stops: after a move that ends at rest, hold its target until the tool tip is within
    #: the robot file's [in_position] band (or its timeout) before the next instruction starts.
    #: The run then has more samples than the plan (`RunResult.waits` says where). `robolang
    #: run` turns it on (off with --no-in-position); off here keeps one sample per setpoint.
    in_position: bool = False


@dataclass(frozen=True)
class FineWait:
    """One in-position wait of a FINE stop: how long the arm was held at the target."""

    line: int  # source line of the move
    instruction: int  # its index in the program
    plan_tick: int  # the plan's setpoint at the target (the wait comes after it)
    row: int  # the run's row of that setpoint; the wait's rows follow it
    ticks: int  # periods held
    seconds: float
    in_position: bool  # False: the timeout ended the wait
    error: float  # m, tip error when the wait ended


class ArmSimulator:
    """The arm and its controller, advanced one controller period at a time."""

    def __init__(self, robot: RobotModel, options: SimOptions = SimOptions()):
        import mujoco

        tables = simulated_joints(robot)  # ValueError naming what the robot file lacks
        period = robot.controller_period
        dt = options.physics_dt
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"physics_dt must be a positive number of seconds, got {dt!r}")
        substeps = round(period / dt)
        if substeps < 1 or abs(substeps * dt - period) > 1e-9 * period:
            raise ValueError(f"physics_dt {dt:g} s must divide the controller period {period:g} s "
                             "into a whole number of steps")
        self._mujoco = mujoco
        self.robot = robot
        self.options = options
        self._period = period
        self._substeps = substeps
        self._n = robot.dof
        self.model = load_model(robot, gravity=options.gravity, physics_dt=dt)
        self.data = mujoco.MjData(self.model)
        # the feedforward gets its own copy of the model (it turns constraints off in it): a
        # copy is ~5x cheaper than compiling the MJCF again
        self._ff = Feedforward(copy.deepcopy(self.model), robot, period) if options.feedforward else None
        motors = [t.motor for t in tables]
        self._counts = [m.encoder_counts_per_rad for m in motors] if options.quantize else None
        # the PID reads the encoders itself (see PidBank): `_follow` hands it the true angles
        self._pid = PidBank([t.pid for t in tables], [m.voltage for m in motors], period,
                            anti_windup=options.anti_windup, encoder_counts=self._counts)
        self._with_ff = options.feedforward
        gains = self._pid.joint_gains()
        self._loop = compile_loop(gains, options.anti_windup, feedforward=options.feedforward)
        self._loop_gains = gains_row(gains)
        if not (self.model.nq == self.model.nv == self.model.nu == self._n):
            raise ValueError("the MuJoCo model must have one hinge and one motor per joint")
        # views of MjData's own memory, made once: the loop packs the voltages into ctrl and
        # copies the joint speeds out as bytes
        self._ctrl, self._qvel = memoryview(self.data.ctrl), memoryview(self.data.qvel)
        self._gain = [m.joint_torque_per_volt for m in motors]
        self._emf = [m.joint_emf_damping for m in motors]
        g = robot.gripper
        self._open_rate = g.max_opening / g.open_time if g.open_time > 0 else math.inf
        self._close_rate = g.max_opening / g.close_time if g.close_time > 0 else math.inf
        self._grip_alpha = 1.0 - math.exp(-period / GRIPPER_TIME_CONSTANT)
        self._tick = 0
        self._q = [0.0] * self._n
        self._measured = [0.0] * self._n
        self._gripper = g.max_opening
        self._volts = [0.0] * self._n

    @property
    def period(self) -> float:
        return self._period

    @property
    def volts(self) -> tuple[float, ...]:
        """The motor voltages of the last step (V)."""
        return tuple(self._volts)

    @property
    def true_q(self) -> tuple[float, ...]:
        """The joint angles before the encoders (rad)."""
        return tuple(self._q)

    def _check(self, name: str, values, n: int | None = None) -> list[float]:
        n = self._n if n is None else n
        out = [float(v) for v in values]
        if len(out) != n:
            raise ValueError(f"{name}: expected {n} values, got {len(out)}")
        for i, v in enumerate(out):
            if not math.isfinite(v):
                raise ValueError(f"{name}[{i}] is {v}: the simulator takes finite setpoints only")
        return out

    def _measure(self, q) -> np.ndarray:
        """The encoder readings of true joint angles (rows of q), rad: round to the nearest count,
        as `PidBank` does in its loop (the same operations, so the same floats)."""
        q = np.asarray(q, dtype=float)
        if self._counts is None:
            return q
        counts = np.asarray(self._counts)
        return np.floor(q * counts + 0.5) / counts

    def reset(self, q0, gripper: float | None = None) -> ArmState:
        """The arm at rest at q0 (rad), integrators empty, fingers at `gripper` (default open)."""
        q0 = self._check("q0", q0)
        if gripper is None:
            gripper = self.robot.gripper.max_opening
        gripper = self._check("gripper", [gripper], 1)[0]
        m, d = self.model, self.data
        self._mujoco.mj_resetData(m, d)
        d.qpos[:] = q0
        self._mujoco.mj_forward(m, d)
        self._tick = 0
        self._q = d.qpos.tolist()
        self._measured = self._measure(self._q).tolist()
        self._pid.reset(self._measured)
        if self._ff is not None:
            self._ff.reset()
        self._gripper = min(max(gripper, 0.0), self.robot.gripper.max_opening)
        self._volts = [0.0] * self._n
        return ArmState(0.0, tuple(self._measured), (0.0,) * self._n, (0.0,) * self._n, self._gripper)

    def step(self, q_ref, qd_ref, qdd_ref, gripper_ref: float) -> ArmState:
        """Advance one controller period towards the setpoint; the state at the period's end."""
        q_ref = self._check("q_ref", q_ref)
        qd_ref = self._check("qd_ref", qd_ref)
        qdd_ref = self._check("qdd_ref", qdd_ref)
        gripper_ref = self._check("gripper_ref", [gripper_ref], 1)[0]
        ff = self._ff.volts(q_ref, qd_ref, qdd_ref) if self._ff is not None else None
        q0 = self._q
        trace = self._follow([q_ref], None if ff is None else [ff])
        self._gripper = self._gripper_follow([gripper_ref], self._gripper)[0]
        torque = self._torques(q0, trace.q, trace.volts)[0].tolist()
        return ArmState(self._tick * self._period, tuple(self._measured), tuple(trace.qd[0].tolist()),
                        tuple(torque), self._gripper)

    def _follow(self, q_refs: list, ffs: list | None) -> "_Trace":
        """The unchecked loop, one controller period per reference (ffs: feedforward volts per
        period, or None): the generated loop of `control_loop` (PID on the encoder readings,
        voltages into MuJoCo, `mj_step`); the recorded encoder readings, torques and gripper
        are computed after it, in numpy."""
        if (ffs is None) == self._with_ff:
            raise ValueError("feedforward volts are given exactly when the simulator has feedforward")
        d = self.data
        out_q, out_qd, out_volts, q = self._loop(
            self._loop_gains, self._pid.inv_period, q_refs, ffs, self._q, *self._pid.state_lists(),
            self._ctrl, self._mujoco.mj_step, self.model, d, self._substeps, d.qpos, self._qvel)
        n = self._n
        true_q = np.array(out_q, dtype=float).reshape(-1, n)
        qd = np.frombuffer(out_qd, dtype=np.float64).reshape(-1, n)
        held = np.array(out_volts, dtype=float).reshape(-1, n)
        measured = self._measure(true_q)
        if len(q_refs):
            self._measured, self._q, self._volts = measured[-1].tolist(), q, held[-1].tolist()
            self._tick += len(q_refs)
        return _Trace(measured, true_q, qd, held)

    def _torques(self, q0, q, volts) -> np.ndarray:
        """Mean motor torque at each joint over each period (N·m), from the held voltage and the
        back-EMF of the mean speed over the period; rows as `q` (true joints after each period)."""
        dq = np.diff(q, axis=0, prepend=np.asarray(q0, dtype=float)[None, :])
        inv_t = 1.0 / self._period
        return np.asarray(self._gain) * volts - np.asarray(self._emf) * dq * inv_t

    def _gripper_follow(self, refs: list[float], g: float) -> list[float]:
        """The finger opening after each period: first-order follow of its setpoint, rate-limited
        by the gripper's open/close time (independent of the arm, so computed apart)."""
        if refs and min(refs) == max(refs) == g:  # at its setpoint already: every move is 0
            return [g] * len(refs)
        alpha = self._grip_alpha
        step_open, step_close = self._open_rate * self._period, self._close_rate * self._period
        out = []
        for ref in refs:
            move = (ref - g) * alpha
            if move > step_open:
                move = step_open
            elif move < -step_close:
                move = -step_close
            g = g + move
            out.append(g)
        return out


@dataclass(frozen=True)
class _Trace:
    """What `_follow` recorded, one row per period, (periods, joints) arrays."""

    measured: np.ndarray
    q: np.ndarray  # true joints
    qd: np.ndarray
    volts: np.ndarray


def _finite_block(block) -> None:
    for name in ("q", "qd", "qdd", "gripper"):
        values = getattr(block, name)
        if not np.isfinite(values).all():
            row = int(np.argwhere(~np.isfinite(values))[0][0])
            raise ValueError(f"setpoint {int(block.tick[row])}: {name} is not finite; "
                             "the simulator takes finite setpoints only")


def _fine_ends(plan) -> dict[int, tuple[int, int]]:
    """Plan tick -> (instruction index, line) of every move that ends at rest (FINE)."""
    return {seg.end_tick: (seg.index, seg.instruction.origin.span.line) for seg in plan.segments
            if seg.fine}


def simulate(plan, robot: RobotModel, options: SimOptions = SimOptions(),
             progress: Callable[[int, int], None] | None = None, *, program=None) -> RunResult:
    """Run the plan's setpoints through the simulated arm; every array has the plan's N samples
    (plus the rows of the in-position waits with `options.in_position`).

    Setpoint k is the reference of the period from row k to row k + 1; row 0 is the arm at rest
    at the first setpoint. `program` (the checked IR) names the files in its order, the main
    script first; without it they are numbered as the plan meets them."""
    from kinematics import tip_positions
    from runtime.run_result import from_arrays
    from runtime.motion.setpoints import iter_blocks, sample_count

    sim = ArmSimulator(robot, options)
    n = sample_count(plan)
    dof = robot.dof
    fine = _fine_ends(plan) if options.in_position else {}
    band, timeout = robot.in_position.band, robot.in_position.timeout
    most = max(1, math.ceil(timeout / plan.period - 1e-9))
    rows_max = n + len(fine) * most
    time = np.empty(rows_max)
    q_ref, qd_ref, qdd_ref = np.empty((rows_max, dof)), np.empty((rows_max, dof)), np.empty((rows_max, dof))
    q, qd, torque = np.empty((rows_max, dof)), np.empty((rows_max, dof)), np.empty((rows_max, dof))
    gripper_ref, gripper = np.empty(rows_max), np.empty(rows_max)
    instruction = np.empty(rows_max, dtype=np.int64)
    # the last setpoint so far: q_ref, its feedforward volts (None without feedforward), gripper_ref
    carry: tuple[list[float], list[float] | None, float] | None = None
    done = 0
    shift = 0  # rows of in-position waits so far: plan tick k is row k + shift
    waits: list[FineWait] = []
    for block in iter_blocks(plan):
        _finite_block(block)
        rows = block.tick + shift
        if not len(rows):
            continue
        time[rows] = rows * plan.period
        q_ref[rows], qd_ref[rows], qdd_ref[rows] = block.q, block.qd, block.qdd
        gripper_ref[rows] = block.gripper
        instruction[rows] = block.instruction
        bq, bg = block.q.tolist(), block.gripper.tolist()
        bff = sim._ff.volts_block(block.q, block.qd, block.qdd) if sim._ff is not None else None
        if carry is None:  # row 0: the arm at rest at the first setpoint
            state = sim.reset(bq[0], bg[0])
            k0 = int(rows[0])
            q[k0], qd[k0], torque[k0], gripper[k0] = state.q, state.qd, state.torque, state.gripper
            targets, refs_q, refs_g = rows[1:], bq[:-1], bg[:-1]
            refs_ff = None if bff is None else bff[:-1]
        else:  # row k follows the period whose reference is setpoint k - 1
            targets, refs_q, refs_g = rows, [carry[0]] + bq[:-1], [carry[2]] + bg[:-1]
            refs_ff = None if bff is None or carry[1] is None else [carry[1]] + bff[:-1]
        carry = (bq[-1], None if bff is None else bff[-1], bg[-1])
        if len(targets):
            q0 = sim._q
            trace = sim._follow(refs_q, refs_ff)
            q[targets], qd[targets] = trace.measured, trace.qd
            torque[targets] = sim._torques(q0, trace.q, trace.volts)
            grips = sim._gripper_follow(refs_g, sim._gripper)
            gripper[targets] = grips
            sim._gripper = grips[-1]
        end = int(block.tick[-1])
        if end in fine:
            index, line = fine[end]
            row = int(rows[-1])
            held, error = 0, 0.0
            goal = tip_positions(robot.geometry, np.asarray(carry[0])[None, :])[0]
            while True:
                error = float(np.linalg.norm(tip_positions(robot.geometry, q[row + held][None, :])[0] - goal))
                if error <= band or held >= most:
                    break
                k = row + held + 1
                q0 = sim._q
                trace = sim._follow([carry[0]], None if carry[1] is None else [carry[1]])
                q[k], qd[k] = trace.measured[0], trace.qd[0]
                torque[k] = sim._torques(q0, trace.q, trace.volts)[0]
                gripper[k] = sim._gripper = sim._gripper_follow([carry[2]], sim._gripper)[0]
                time[k] = k * plan.period
                q_ref[k], qd_ref[k], qdd_ref[k] = carry[0], 0.0, 0.0
                gripper_ref[k], instruction[k] = carry[2], index
                held += 1
            waits.append(FineWait(line, index, end, row, held, held * plan.period,
                                  error <= band, error))
            shift += held
        before, done = done, done + len(block)
        if progress is not None:
            for mark in range((before // PROGRESS_EVERY + 1) * PROGRESS_EVERY, done + 1, PROGRESS_EVERY):
                progress(mark, n)
    if progress is not None:
        progress(n, n)
    used = n + shift
    arrays = dict(time=time[:used], q_ref=q_ref[:used], qd_ref=qd_ref[:used], q=q[:used],
                  qd=qd[:used], torque=torque[:used], gripper_ref=gripper_ref[:used],
                  gripper=gripper[:used], instruction=instruction[:used])
    return from_arrays(plan, robot, program, arrays, tuple(waits))
