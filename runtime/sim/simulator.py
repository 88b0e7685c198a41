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
import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterator

import numpy as np

from runtime.arm_state import ArmState

from .control_loop import compile_loop, gains_row
from .feedforward import Feedforward
from .mjcf import compiled_model, load_model, simulated_joints
from .pid import PidBank

if TYPE_CHECKING:
    from kinematics.robot import RobotModel
    from runtime.motion.setpoints import SetpointBlock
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

    def __init__(self, robot: RobotModel, options: SimOptions = SimOptions(), *, share_model: bool = False):
        """`share_model`: step the compiled model itself (and give the feedforward the compiled
        one without constraints) instead of copies, for a simulator that never leaves its
        caller and whose models nobody changes (`simulate`'s): a copy is most of the time a
        short run spends building its arm outside MuJoCo's data."""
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
        if share_model:
            self.model = compiled_model(robot, gravity=options.gravity, physics_dt=dt)
        else:
            self.model = load_model(robot, gravity=options.gravity, physics_dt=dt)
        self.data = mujoco.MjData(self.model)
        # the feedforward gets its own model, constraints off (a copy is ~5x cheaper than
        # compiling the MJCF again; shared, the one compiled that way before). Shared, it also
        # computes in the arm's MjData (a second one costs as much as the model's copy): the
        # arm's integration state is put back after it (`_feedforward`)
        self._ff = None
        self._ff_on_arm = share_model
        if options.feedforward:
            inverse = (compiled_model(robot, gravity=options.gravity, physics_dt=dt, constraints=False)
                       if share_model else copy.deepcopy(self.model))
            self._ff = Feedforward(inverse, robot, period, data=self.data if share_model else None)
        motors = [t.motor for t in tables]
        self._counts = [m.encoder_counts_per_rad for m in motors] if options.quantize else None
        self._counts_array = None if self._counts is None else np.asarray(self._counts)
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
        # records them, the joints and their speeds as bytes
        self._ctrl, self._qpos, self._qvel = (memoryview(x) for x in (self.data.ctrl, self.data.qpos,
                                                                       self.data.qvel))
        self._state_size = mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION)
        self._row = f"{self._n}d"  # one row of the loop's records, for struct
        self._row_size = struct.calcsize(self._row)
        self._gain = [m.joint_torque_per_volt for m in motors]
        self._emf = [m.joint_emf_damping for m in motors]
        g = robot.gripper
        self._open_rate = g.max_opening / g.open_time if g.open_time > 0 else math.inf
        self._close_rate = g.max_opening / g.close_time if g.close_time > 0 else math.inf
        self._grip_alpha = 1.0 - math.exp(-period / GRIPPER_TIME_CONSTANT)
        self._tick = 0
        self._q = [0.0] * self._n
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
        counts = self._counts_array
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
        measured = self._measured
        self._pid.reset(measured)
        if self._ff is not None:
            self._ff.reset()
        self._gripper = min(max(gripper, 0.0), self.robot.gripper.max_opening)
        self._volts = [0.0] * self._n
        return ArmState(0.0, tuple(measured), (0.0,) * self._n, (0.0,) * self._n, self._gripper)

    def step(self, q_ref, qd_ref, qdd_ref, gripper_ref: float) -> ArmState:
        """Advance one controller period towards the setpoint; the state at the period's end."""
        q_ref = self._check("q_ref", q_ref)
        qd_ref = self._check("qd_ref", qd_ref)
        qdd_ref = self._check("qdd_ref", qdd_ref)
        gripper_ref = self._check("gripper_ref", [gripper_ref], 1)[0]
        ff = self._feedforward(self._ff.volts, q_ref, qd_ref, qdd_ref) if self._ff is not None else None
        q0 = self._q
        _, speeds, _, q = self._loop_once([q_ref], None if ff is None else [ff])
        self._gripper = self._gripper_follow([gripper_ref], self._gripper)[0]
        # `_torques` of one row, in plain floats (the same operations, so the same floats)
        inv_t = 1.0 / self._period
        torque = tuple(gain * v - emf * (after - before) * inv_t
                       for gain, v, emf, after, before in zip(self._gain, self._volts, self._emf, q, q0))
        return ArmState(self._tick * self._period, tuple(self._measured), struct.unpack(self._row, speeds),
                        torque, self._gripper)

    def _feedforward(self, volts: Callable, q, qd, qdd):
        """`volts(q, qd, qdd)` (a method of the feedforward); when it computes in the arm's MjData,
        the arm's integration state is saved before and set back after (the next steps are then
        the same floats: see `_save`)."""
        if not self._ff_on_arm:
            return volts(q, qd, qdd)
        m, d, mujoco = self.model, self.data, self._mujoco
        physics = np.empty(self._state_size)
        mujoco.mj_getState(m, d, physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        try:
            return volts(q, qd, qdd)
        finally:
            mujoco.mj_setState(m, d, physics, mujoco.mjtState.mjSTATE_INTEGRATION)

    def _feedforward_block(self, q, qd, qdd) -> list[list[float]]:
        """The feedforward volts of rows of references (`Feedforward.volts_block`)."""
        assert self._ff is not None
        return self._feedforward(self._ff.volts_block, q, qd, qdd)

    @property
    def _measured(self) -> list[float]:
        """The encoder readings of the arm now (rad): `_measure` of one row, in plain floats."""
        if self._counts is None:
            return list(self._q)
        return [math.floor(x * c + 0.5) / c for x, c in zip(self._q, self._counts)]

    def _loop_once(self, q_refs: list, ffs: list | None) -> tuple[bytearray, bytearray, bytearray, list]:
        """The generated loop over these references; the simulator's state follows it. Returns
        what it recorded (bytes of float64 rows: true joints, speeds, voltages) and the joints."""
        if (ffs is None) == self._with_ff:
            raise ValueError("feedforward volts are given exactly when the simulator has feedforward")
        d = self.data
        out_q, out_qd, out_volts, q = self._loop(
            self._loop_gains, self._pid.inv_period, q_refs, ffs, self._q, *self._pid.state_lists(),
            self._ctrl, self._mujoco.mj_step, self.model, d, self._substeps, d.qpos, self._qpos, self._qvel)
        if q_refs:
            self._q, self._volts = q, list(struct.unpack_from(self._row, out_volts, len(out_volts) - self._row_size))
            self._tick += len(q_refs)
        return out_q, out_qd, out_volts, q

    def _run(self, q_refs: list, ffs: list | None) -> "_Trace":
        """The unchecked loop, one controller period per reference (ffs: feedforward volts per
        period, or None): the generated loop of `control_loop` (PID on the encoder readings,
        voltages into MuJoCo, `mj_step`). What it records are the true joints, speeds and held
        voltages; encoder readings and torques follow from them in numpy (`_measure`, `_torques`)."""
        recorded = self._loop_once(q_refs, ffs)[:3]
        return _Trace(*(np.frombuffer(rows, dtype=np.float64).reshape(-1, self._n) for rows in recorded))

    def _save(self) -> "_Saved":
        """Everything the next periods depend on, to go back to (`_restore`)."""
        m, d, mujoco = self.model, self.data, self._mujoco
        physics = np.empty(self._state_size)
        mujoco.mj_getState(m, d, physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        pid = tuple(list(x) for x in self._pid.state_lists())
        return _Saved(physics, pid, self._q, self._volts, self._tick)

    def _restore(self, saved: "_Saved") -> None:
        mujoco = self._mujoco
        mujoco.mj_setState(self.model, self.data, saved.physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        lists: tuple[list, ...] = self._pid.state_lists()
        for live, kept in zip(lists, saved.pid):
            live[:] = kept
        self._q, self._volts, self._tick = saved.q, saved.volts, saved.tick

    def _torques(self, before: np.ndarray, after: np.ndarray, volts: np.ndarray) -> np.ndarray:
        """Mean motor torque at each joint over each period (N·m), from the held voltage and the
        back-EMF of the mean speed over the period: rows of true joints at each period's start
        (`before`) and end (`after`) and the voltage held in between."""
        inv_t = 1.0 / self._period
        return np.asarray(self._gain) * volts - np.asarray(self._emf) * (after - before) * inv_t

    def _gripper_follow(self, refs: list[float], g: float) -> list[float]:
        """The finger opening after each period: first-order follow of its setpoint, rate-limited
        by the gripper's open/close time (independent of the arm, so computed apart). Under a
        constant setpoint the follow stops changing g after a while (the step rounds to nothing,
        often an ulp short of the setpoint): from there on every period is that g, for as long
        as the setpoint stays the same (the rest of the run of equal setpoints is copied)."""
        alpha = self._grip_alpha
        step_open, step_close = self._open_rate * self._period, self._close_rate * self._period
        out: list[float] = []
        k, n = 0, len(refs)
        while k < n:
            ref = refs[k]
            move = (ref - g) * alpha
            if move > step_open:
                move = step_open
            elif move < -step_close:
                move = -step_close
            if g + move == g:  # g stays: the same step from the same g while the setpoint stays
                end = _run_end(refs, k, ref)
                out += [g] * (end - k)
                k = end
                continue
            g = g + move
            out.append(g)
            k += 1
        return out


def _run_end(values: list, start: int, value) -> int:
    """The index after the run of `value` that starts at values[start]: slices of doubling
    length compared at once (a DELAY of an hour is one run), the last one element by element."""
    n, end, size = len(values), start + 1, 8
    while end < n:
        stop = min(n, end + size)
        if values[end:stop] != [value] * (stop - end):
            while values[end] == value:
                end += 1
            return end
        end, size = stop, 2 * size
    return end


@dataclass(frozen=True)
class _Trace:
    """What `_run` recorded, one row per period, (periods, joints) arrays."""

    q: np.ndarray  # true joints at the period's end
    qd: np.ndarray
    volts: np.ndarray


@dataclass(frozen=True)
class _Saved:
    """The simulator at one instant: MuJoCo's integration state (positions, speeds, controls,
    the solver's warm start, time: what makes the next steps the same floats), the PID's state
    and the last readings."""

    physics: np.ndarray
    pid: tuple[list, ...]
    q: list[float]
    volts: list[float]
    tick: int


def _finite_block(block) -> None:
    """ValueError naming the first setpoint that is not finite. (A sum of finite numbers is
    finite unless it overflows: one sum per array clears a block, the search runs otherwise.)"""
    if all(math.isfinite(float(getattr(block, name).sum())) for name in ("q", "qd", "qdd", "gripper")):
        return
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


class _Rows:
    """The run's arrays, allocated once for the longest run (every FINE wait to its timeout).
    The loop records the true joints and held voltages; the encoder readings and torques of all
    rows are computed from them at the end (`finish`), in two numpy passes instead of one a block."""

    NAMES = ("time", "q_ref", "qd_ref", "q", "qd", "torque", "gripper_ref", "gripper", "instruction")

    def __init__(self, size: int, dof: int):
        self.time, self.gripper_ref, self.gripper = np.empty(size), np.empty(size), np.empty(size)
        self.q_ref, self.qd_ref, self.qdd_ref = (np.empty((size, dof)) for _ in range(3))
        self.true_q, self.qd, self.volts = (np.empty((size, dof)) for _ in range(3))
        self.instruction = np.empty(size, dtype=np.int64)

    def record(self, rows, trace: _Trace) -> None:
        self.true_q[rows], self.qd[rows], self.volts[rows] = trace.q, trace.qd, trace.volts

    def finish(self, used: int, sim: ArmSimulator) -> dict[str, np.ndarray]:
        """The arrays of a run of `used` rows: row 0 the arm at rest, each later row the state
        after the period that ends there."""
        true = self.true_q[:used]
        torque = np.empty_like(true)
        torque[0] = 0.0
        torque[1:] = sim._torques(true[:-1], true[1:], self.volts[1:used])
        arrays = {"q": sim._measure(true), "torque": torque}
        for name in self.NAMES:
            if name not in arrays:
                arrays[name] = getattr(self, name)[:used]
        return arrays


def _rows(ticks: np.ndarray, shift: int):
    """The run's rows of these setpoint ticks: a slice where the ticks are consecutive (they are
    unless a segment is skipped), else the ticks themselves (numpy indexes with either)."""
    first, count = int(ticks[0]), ticks.size
    if int(ticks[-1]) - first == count - 1:
        return slice(first + shift, first + shift + count)
    return ticks + shift


SETPOINT_BATCH = 20_000  # setpoints generated before the physics runs them (about 3 MB)
_FIELDS = ("tick", "q", "qd", "qdd", "gripper", "instruction")


@dataclass(frozen=True, eq=False)
class _Batch:
    """Setpoint blocks joined end to end: their arrays, the references as lists (one `tolist` a
    batch, not one a block) and the feedforward volts, and the row after each block (`ends`)."""

    tick: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    gripper: np.ndarray
    instruction: np.ndarray
    ends: list[int]
    q_list: list
    gripper_list: list
    ff: list | None


def _batches(blocks: Iterator[SetpointBlock], volts: Callable | None) -> Iterator[_Batch]:
    """The setpoints in order, `ticks` or so at a time: generated, checked finite and their
    feedforward computed before any of them is simulated. Generating a window of setpoints
    between two segments' physics cost the run several times what it costs alone (measured:
    2-5 ms against 0.8 ms on examples/pick_and_place.robot, the numpy temporaries, the inverse
    dynamics' MjData and the stepped one taking turns in the caches); in batches the phases
    alternate once per batch, and memory stays bounded for any length of program. `volts` is
    `Feedforward.volts_block` (None: no feedforward)."""
    ticks = SETPOINT_BATCH  # (read here: the tests run small batches)
    batch: list[SetpointBlock] = []
    size = 0
    for block in blocks:
        if not len(block):
            continue
        batch.append(block)
        size += len(block)
        if size >= ticks:
            yield _join(batch, volts)
            batch, size = [], 0
    if batch:
        yield _join(batch, volts)


def _join(blocks: list[SetpointBlock], volts: Callable | None) -> _Batch:
    arrays = [np.concatenate([getattr(b, name) for b in blocks]) if len(blocks) > 1
              else getattr(blocks[0], name) for name in _FIELDS]
    tick, q, qd, qdd, gripper, instruction = arrays
    # a sum of finite numbers is finite unless it overflows: one sum per array clears the batch,
    # else each block is searched in turn, as the stream meets them (`_finite_block`)
    if not all(math.isfinite(float(a.sum())) for a in (q, qd, qdd, gripper)):
        for block in blocks:
            _finite_block(block)
    ends, end = [], 0
    for block in blocks:
        end += len(block)
        ends.append(end)
    return _Batch(tick, q, qd, qdd, gripper, instruction, ends, q.tolist(), gripper.tolist(),
                  None if volts is None else volts(q, qd, qdd))


def _stretches(batch: _Batch, fine: dict, done: int) -> list[tuple[int, int]]:
    """The batch cut into runs of the loop, [start, end) in its rows: at every block end that
    is a FINE stop (its in-position wait follows) or that reaches a progress mark (`done`
    setpoints before the batch), so that the waits and the progress calls come where they came
    a block at a time; one loop call for everything in between."""
    cuts, start = [], 0
    ticks = batch.tick
    for end in batch.ends:
        if int(ticks[end - 1]) in fine or (done + end) // PROGRESS_EVERY > (done + start) // PROGRESS_EVERY:
            cuts.append((start, end))
            start = end
    if start < len(ticks):
        cuts.append((start, len(ticks)))
    return cuts


def simulate(plan, robot: RobotModel, options: SimOptions = SimOptions(),
             progress: Callable[[int, int], None] | None = None, *, program=None) -> RunResult:
    """Run the plan's setpoints through the simulated arm; every array has the plan's N samples
    (plus the rows of the in-position waits with `options.in_position`).

    Setpoint k is the reference of the period from row k to row k + 1; row 0 is the arm at rest
    at the first setpoint. `program` (the checked IR) names the files in its order, the main
    script first; without it they are numbered as the plan meets them."""
    from runtime.motion.setpoints import iter_blocks, sample_count
    from runtime.report import measured_tool
    from runtime.run_result import from_arrays

    sim = ArmSimulator(robot, options, share_model=True)
    tool = measured_tool(robot, plan)  # FINE waits measure the tip at the program's TOOL
    n = sample_count(plan)
    fine = _fine_ends(plan) if options.in_position else {}
    most = max(1, math.ceil(robot.in_position.timeout / plan.period - 1e-9))
    out = _Rows(n + len(fine) * most, robot.dof)
    # the last setpoint so far: q_ref, its feedforward volts (None without feedforward), gripper_ref
    carry: tuple[list[float], list[float] | None, float] | None = None
    done = 0
    shift = 0  # rows of in-position waits so far: plan tick k is row k + shift
    waits: list[FineWait] = []
    for batch in _batches(iter_blocks(plan), None if sim._ff is None else sim._feedforward_block):
        q_list, g_list, ff = batch.q_list, batch.gripper_list, batch.ff
        for start, end in _stretches(batch, fine, done):
            ticks = batch.tick[start:end]
            rows = _rows(ticks, shift)
            out.time[rows] = (ticks + shift) * plan.period
            out.q_ref[rows], out.qd_ref[rows] = batch.q[start:end], batch.qd[start:end]
            out.qdd_ref[rows] = batch.qdd[start:end]
            out.gripper_ref[rows] = batch.gripper[start:end]
            out.instruction[rows] = batch.instruction[start:end]
            # the references of the stretch's periods: the setpoints shifted by one (setpoint
            # k - 1 leads to row k)
            if carry is None:  # row 0: the arm at rest at the first setpoint
                first = int(ticks[0]) + shift
                state = sim.reset(q_list[start], g_list[start])
                out.true_q[first], out.qd[first], out.gripper[first] = sim._q, state.qd, state.gripper
                targets = slice(first + 1, first + end - start) if isinstance(rows, slice) else rows[1:]
                refs_q, refs_g = q_list[start:end - 1], g_list[start:end - 1]
                refs_ff = None if ff is None else ff[start:end - 1]
            elif start:  # the previous setpoint is the batch's row before
                targets = rows
                refs_q, refs_g = q_list[start - 1:end - 1], g_list[start - 1:end - 1]
                refs_ff = None if ff is None else ff[start - 1:end - 1]
            else:  # the first stretch of a later batch: the previous setpoint is the carried one
                targets = rows
                refs_q, refs_g = [carry[0], *q_list[:end - 1]], [carry[2], *g_list[:end - 1]]
                refs_ff = None if ff is None or carry[1] is None else [carry[1], *ff[:end - 1]]
            carry = (q_list[end - 1], None if ff is None else ff[end - 1], g_list[end - 1])
            if refs_q:
                out.record(targets, sim._run(refs_q, refs_ff))
                grips = sim._gripper_follow(refs_g, sim._gripper)
                out.gripper[targets] = grips
                sim._gripper = grips[-1]
            last = int(ticks[-1])
            if last in fine:
                index, line = fine[last]
                row = last + shift
                held, error = _hold(sim, out, row, carry, index, tool, most, plan.period)
                waits.append(FineWait(line, index, last, row, held, held * plan.period,
                                      error <= robot.in_position.band, error))
                shift += held
            before, done = done, done + end - start
            if progress is not None:
                for mark in range((before // PROGRESS_EVERY + 1) * PROGRESS_EVERY, done + 1, PROGRESS_EVERY):
                    progress(mark, n)
    if progress is not None:
        progress(n, n)
    return from_arrays(plan, robot, program, out.finish(n + shift, sim), tuple(waits))


HOLD_CHUNK = (4, 8)  # periods of a FINE wait simulated at a time: the first chunk, the largest


def _hold(sim: ArmSimulator, out: _Rows, row: int, carry, index: int, robot: RobotModel,
          most: int, period: float) -> tuple[int, float]:
    """A FINE stop's in-position wait after `row`: hold the target until the tool tip (of
    `robot`'s tool: the program's TOOL) is within the robot's band of it (checked at every
    period's end) or `most` periods have passed; the wait's rows follow `row`. Returns (periods
    held, tip error when the wait ended).

    Periods are simulated a chunk at a time and their tip errors computed together; when the tip
    arrives inside a chunk, the simulator goes back to the chunk's start (`_save`/`_restore`,
    MuJoCo's whole integration state: the replay is the same floats) and runs up to there. What
    does not change during the wait (the references, times, gripper) is written once for the
    whole wait, and the exact length of a tip error (as np.linalg.norm takes it) is taken only
    where the decision or the reported error needs it (`_first_in_band`)."""
    from kinematics import tip_positions

    target, ff, grip = carry
    band, geometry = robot.in_position.band, robot.geometry
    goal = tip_positions(geometry, np.asarray(target)[None, :])[0]
    error = float(np.linalg.norm(tip_positions(geometry, sim._measure([sim._q]))[0] - goal))
    held, chunk = 0, HOLD_CHUNK[0]
    while error > band and held < most:
        size = min(chunk, most - held)
        saved = sim._save()
        trace = sim._run([target] * size, None if ff is None else [ff] * size)
        arrived, error = _first_in_band(tip_positions(geometry, sim._measure(trace.q)) - goal, band)
        if arrived < size:  # in position before the chunk's end: run up to there only (inclusive)
            size = arrived
            sim._restore(saved)
            trace = sim._run([target] * size, None if ff is None else [ff] * size)
        out.record(slice(row + held + 1, row + held + 1 + size), trace)
        held += size
        chunk = min(2 * chunk, HOLD_CHUNK[1])
    if held:
        rows = slice(row + 1, row + 1 + held)
        grips = sim._gripper_follow([grip] * held, sim._gripper)
        out.gripper[rows] = grips
        sim._gripper = grips[-1]
        out.time[rows] = np.arange(rows.start, rows.stop) * period
        out.q_ref[rows], out.qd_ref[rows], out.qdd_ref[rows] = target, 0.0, 0.0
        out.gripper_ref[rows], out.instruction[rows] = grip, index
    return held, error


# Relative margin by which a length summed in another order (numpy's row sum against the dot
# product np.linalg.norm uses) can differ: a few ulps for three squares, taken generously.
_LENGTH_SLACK = 1e-12


def _first_in_band(offsets: np.ndarray, band: float) -> tuple[int, float]:
    """(rows of tip offsets (n, 3) up to and including the first whose length is within `band`,
    or n if none is; the length of that row, or of the last). The lengths are np.linalg.norm's
    (the square root of the row's dot product with itself); all rows are measured in one numpy
    call, and a row only gets the exact length where that call cannot tell it from the band."""
    rough = np.sqrt((offsets * offsets).sum(axis=1))
    for k in np.flatnonzero(rough <= band * (1.0 + _LENGTH_SLACK)).tolist():
        tip = offsets[k]
        length = math.sqrt(tip.dot(tip))
        if length <= band:
            return k + 1, length
    tip = offsets[-1]
    return offsets.shape[0], math.sqrt(tip.dot(tip))
