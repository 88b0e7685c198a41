"""The simulated arm: MuJoCo physics, DC motors through their gears, a PID per joint.

One `step` is one controller period (robot.controller_period, 10 ms on the SCORBOT): the
controller reads the encoders, computes a voltage per motor (PID, plus model feedforward if
asked), and holds it (zero-order hold) while MuJoCo integrates `period / physics_dt` physics
steps. The motors are MuJoCo actuators whose control is the voltage (see `mjcf.py`), so the
torque-speed line — the torque limit at every speed — is applied at every physics step, not
once per period.

Timing: `step(ref_k)` runs from t_k to t_{k+1} with the error ref_k − q(t_k) and returns the
state at t_{k+1}. `simulate` pairs setpoint k with the measured state at t_k, so q[k] and
q_ref[k] in a `SimulationRun` are compared at the same instant.

The program starts with the arm at rest at the first setpoint and the PID integrators at zero,
as on power-up: without feedforward the arm first sags a little under gravity until the integral
catches up. The gripper is a rate-limited first-order follow of its setpoint (no fingers are
simulated; their mass is in the last link).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .feedforward import Feedforward
from .mjcf import load_model, missing_dynamics_message
from .pid import PidBank

GRIPPER_TIME_CONSTANT = 0.02  # s: finger lag behind its (already ramped) setpoint; chosen
PROGRESS_EVERY = 5000  # samples between progress callbacks


@dataclass(frozen=True)
class SimOptions:
    gravity: bool = True
    feedforward: bool = False
    quantize: bool = True
    physics_dt: float = 0.001
    anti_windup: bool = True  # off only to show what it prevents (tests)


@dataclass(frozen=True)
class ArmState:
    time: float
    q: tuple[float, ...]  # measured joints (after quantization if on), rad
    qd: tuple[float, ...]  # joint speeds from the physics (no tachometer noise), rad/s
    torque: tuple[float, ...]  # motor torque at the joint, mean over the last period, N·m
    gripper: float  # finger opening, m


class ArmSimulator:
    """The arm and its controller, advanced one controller period at a time."""

    def __init__(self, robot, options: SimOptions = SimOptions()):
        import mujoco

        message = missing_dynamics_message(robot)
        if message is not None:
            raise ValueError(message)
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
        self._ff = (Feedforward(load_model(robot, gravity=options.gravity, physics_dt=dt), robot, period)
                    if options.feedforward else None)
        motors = [j.motor for j in robot.joints]
        self._pid = PidBank([j.pid for j in robot.joints], [m.voltage for m in motors], period,
                            anti_windup=options.anti_windup)
        self._gain = [m.joint_torque_per_volt for m in motors]
        self._emf = [m.joint_emf_damping for m in motors]
        self._counts = [m.encoder_counts_per_rad for m in motors] if options.quantize else None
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

    def _measure(self, q: list[float]) -> list[float]:
        counts = self._counts
        if counts is None:
            return q
        return [math.floor(q[i] * counts[i] + 0.5) / counts[i] for i in range(len(q))]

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
        self._measured = self._measure(self._q)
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
        qd, torque = self._advance(q_ref, qd_ref, qdd_ref, gripper_ref)
        return ArmState(self._tick * self._period, tuple(self._measured), tuple(qd), tuple(torque),
                        self._gripper)

    def _advance(self, q_ref, qd_ref, qdd_ref, gripper_ref: float):
        """The unchecked step: (true joint speeds, mean joint torques); updates the state."""
        ff = self._ff.volts(q_ref, qd_ref, qdd_ref) if self._ff is not None else None
        volts = self._pid.update(q_ref, self._measured, ff)
        d = self.data
        d.ctrl[:] = volts
        self._mujoco.mj_step(self.model, d, nstep=self._substeps)
        q0 = self._q
        q = d.qpos.tolist()
        inv_t = 1.0 / self._period
        gain, emf = self._gain, self._emf
        torque = [gain[i] * volts[i] - emf[i] * (q[i] - q0[i]) * inv_t for i in range(self._n)]
        self._q = q
        self._measured = self._measure(q)
        self._volts = volts
        self._tick += 1
        # fingers: first-order follow, rate-limited by the gripper's open/close time
        g = self._gripper
        move = (gripper_ref - g) * self._grip_alpha
        step_open, step_close = self._open_rate * self._period, self._close_rate * self._period
        if move > step_open:
            move = step_open
        elif move < -step_close:
            move = -step_close
        self._gripper = g + move
        return d.qvel.tolist(), torque


@dataclass(frozen=True, eq=False)
class SimulationRun:
    """Arrays over all setpoints (N rows, the plan's sample count); row k is time k·period."""

    time: np.ndarray  # (N,) s
    q_ref: np.ndarray  # (N, 5) rad
    qd_ref: np.ndarray  # (N, 5) rad/s
    q: np.ndarray  # (N, 5) measured, rad
    qd: np.ndarray  # (N, 5) rad/s
    torque: np.ndarray  # (N, 5) N·m, mean over the period that ends at row k (0 at row 0)
    gripper_ref: np.ndarray  # (N,) m
    gripper: np.ndarray  # (N,) m
    instruction: np.ndarray  # (N,) int, index into the program's instructions

    def __len__(self) -> int:
        return int(self.time.size)


def _finite_block(block) -> None:
    for name in ("q", "qd", "qdd", "gripper"):
        values = getattr(block, name)
        if not np.isfinite(values).all():
            row = int(np.argwhere(~np.isfinite(values))[0][0])
            raise ValueError(f"setpoint {int(block.tick[row])}: {name} is not finite; "
                             "the simulator takes finite setpoints only")


def simulate(plan, robot, options: SimOptions = SimOptions(),
             progress: Callable[[int, int], None] | None = None) -> SimulationRun:
    """Run the plan's setpoints through the simulated arm; every array has the plan's N samples."""
    from runtime.setpoints import iter_blocks, sample_count

    sim = ArmSimulator(robot, options)
    n = sample_count(plan)
    dof = robot.dof
    time = np.empty(n)
    q_ref, qd_ref, qdd_ref = np.empty((n, dof)), np.empty((n, dof)), np.empty((n, dof))
    q, qd, torque = np.empty((n, dof)), np.empty((n, dof)), np.empty((n, dof))
    gripper_ref, gripper = np.empty(n), np.empty(n)
    instruction = np.empty(n, dtype=np.int64)
    previous = None
    done = 0
    for block in iter_blocks(plan):
        _finite_block(block)
        rows = block.tick
        time[rows] = block.time
        q_ref[rows], qd_ref[rows], qdd_ref[rows] = block.q, block.qd, block.qdd
        gripper_ref[rows] = block.gripper
        instruction[rows] = block.instruction
        bq, bqd, bqdd = block.q.tolist(), block.qd.tolist(), block.qdd.tolist()
        bg = block.gripper.tolist()
        for j, k in enumerate(rows.tolist()):
            if previous is None:
                state = sim.reset(bq[j], bg[j])
                q[k], qd[k], torque[k], gripper[k] = state.q, state.qd, state.torque, state.gripper
            else:
                speeds, tau = sim._advance(*previous)
                q[k], qd[k], torque[k], gripper[k] = sim._measured, speeds, tau, sim._gripper
            previous = (bq[j], bqd[j], bqdd[j], bg[j])
            done += 1
            if progress is not None and done % PROGRESS_EVERY == 0:
                progress(done, n)
    if progress is not None:
        progress(n, n)
    return SimulationRun(time, q_ref, qd_ref, q, qd, torque, gripper_ref, gripper, instruction)
