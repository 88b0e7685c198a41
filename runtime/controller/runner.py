"""The real-time loop: one thread owns the arm and feeds it a setpoint every controller period.

Everything that touches the arm or the run state happens here, so nothing needs a lock:
other threads post `Command`s (drained without blocking at each tick) and read `snapshot`, an
immutable dict replaced every tick. The loop never waits on a client or the disk: telemetry
goes to `Stream`, which only appends to bounded queues. Deadlines are absolute
(start + k · period / time_scale), so lateness never accumulates; a tick more than RESYNC late
(e.g. the machine was suspended) restarts the schedule instead of racing to catch up.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import concurrent.futures
import queue
import threading
import time
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from . import scaling, sched
from .io import HorizonPoint, OutputPoint, ReadPoint, WaitPoint, channels_on, describe
from .live import Answer, Decision, Start, splice
from .trajectory import Trajectory

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

POLICIES = ("continue", "hold", "stop")
IDLE_WALL_PERIOD = 0.5  # s of wall time between telemetry samples while nothing runs
FAULT_ERROR = 0.5  # rad of joint tracking error that faults the run
RESYNC = 0.25  # s late: give up catching up and restart the schedule
# The ramp bounds the sampled acceleration to this share of each limit: its bound is linearised
# once per tick, and without a margin the samples still overshot by up to 3 % where q'' changes
# fast (tests/controller/test_ramp_sampled.py). Where the plan itself is above it, the ramp holds
# the rate until it can slow down inside the limit.
RAMP_MARGIN = 0.93
MAX_WAITS_LISTED = 100  # in-position waits a run's summary lists one by one (all are counted)


class CommandError(Exception):
    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code, self.message = code, message


@dataclass(frozen=True)
class Command:
    """A request to the loop; `reply` gets a dict or a CommandError."""

    name: str  # start, pause, resume, stop, release, link_lost
    conn: int | None = None
    args: dict = field(default_factory=dict)
    reply: concurrent.futures.Future = field(default_factory=concurrent.futures.Future)


@dataclass(eq=False)
class Active:
    """The run in progress (mutable, owned by the loop thread)."""

    run_id: int
    kind: str
    trajectory: Trajectory
    bound: int | None  # connection whose loss applies the link-loss policy
    start_tick: int
    tick: int | None = 0  # on the plan's tick grid while never slowed; None once off it
    tau: float = 0.0
    rate: float = 1.0
    rate_dot: float = 0.0  # ṙ applied on the last tick (the ramp bounds the sampled accel)
    target: float = 1.0
    intent: str = "run"  # run, pause, stop
    samples: int = 0
    first_seq: int | None = None
    max_tip_error: float = 0.0  # m
    max_joint_error: float = 0.0  # rad
    at_rest_reported: bool = False
    io_next: int = 0  # the trajectory's next I/O point (runtime.controller.io)
    waiting: WaitPoint | None = None  # the WAIT holding the arm
    waited: int = 0  # ticks it has held (not counting while paused)
    end_reason: str | None = None  # why a run stops by itself (a wait that ended off plan)
    # FINE stops (on the tick grid): hold the target until the tip is within the robot file's
    # in-position band or its timeout; `holding` is the tick held, `waits` what each took
    in_position: bool = True
    tip_error: float = 0.0  # m, of the last sample
    holding: int | None = None
    hold_start: int = 0  # `samples` when the hold began
    fine_waited: set = field(default_factory=set)  # FINE ticks already held
    waits: list = field(default_factory=list)  # the first MAX_WAITS_LISTED, for the summary
    wait_count: int = 0
    wait_total: float = 0.0  # s
    wait_timeouts: int = 0
    # live decisions (runtime.controller.live): the answers the run's questions had, in order,
    # and the decision whose re-plan the arm is held for (at rest where it was decided)
    answers: list = field(default_factory=list)
    deciding: Decision | None = None
    idle_until_input: bool = False  # a plan that took no time: re-plan once an input changes
    decided_at: float = 0.0  # perf_counter time of the request
    decisions: int = 0
    halted: bool = False  # stopped at rest where the run could not go on: held there, not ramped
    # a WAIT with a TIMEOUT has the rest after its other outcome planned while it holds the arm
    # (`speculation`); the answer (`prepared`: a rest, or why there is none) is used at once
    # if the wait does end that way
    speculation: Decision | None = None
    prepared: tuple | None = None  # (rest Trajectory or None, reason or None)

    @property
    def held_at_point(self) -> bool:
        """Held at rest at an I/O point: a WAIT holding, or a decision's rest being planned."""
        return self.waiting is not None or self.deciding is not None


class LoopStats:
    """Wake-up lateness of the loop (s), for status and benchmarks."""

    def __init__(self) -> None:
        self.recent: deque = deque(maxlen=4096)
        self.ticks = 0
        self.max_late = 0.0
        self.resyncs = 0
        self.max_work = 0.0

    def summary(self) -> dict:
        late = sorted(self.recent)
        pick = (lambda f: late[min(len(late) - 1, int(f * len(late)))] * 1e3) if late else (
            lambda f: 0.0)
        return {"ticks": self.ticks, "late_ms_p50": round(pick(0.5), 3),
                "late_ms_p99": round(pick(0.99), 3), "late_ms_max": round(self.max_late * 1e3, 3),
                "work_ms_max": round(self.max_work * 1e3, 3), "resyncs": self.resyncs}


class Runner:
    def __init__(self, arm, robot: RobotModel, stream, log, time_scale: float = 1.0,
                 policy: str = "continue", arm_kind: str = "ideal", homed: bool = True,
                 on_decision: Callable[[Decision], None] | None = None) -> None:
        from kinematics import Arm

        if policy not in POLICIES:
            raise ValueError(f"link-loss policy must be one of {POLICIES}")
        self.arm, self.robot, self.stream, self.log = arm, robot, stream, log
        # where a live decision goes to have the rest planned: called on the loop's thread, so it
        # must not block (the controller queues it); None: an off-plan answer stops the run
        self.on_decision = on_decision
        self.kinematics = Arm.from_model(robot)
        self._tool_arms: dict[float, object] = {}  # tcp -> Arm, for runs with a TOOL
        self.period = float(arm.period)
        self.time_scale = float(time_scale)
        self.policy = policy
        self.arm_kind = arm_kind
        self.max_accel = np.array(robot.max_accels, dtype=float) * RAMP_MARGIN
        self.commands: queue.SimpleQueue = queue.SimpleQueue()
        self.stats = LoopStats()
        self.state = "idle"
        self.active: Active | None = None
        self.last_run: dict | None = None
        self.hold_q = np.array(robot.home, dtype=float)
        self.hold_gripper = float(robot.gripper.max_opening)
        # False after an unclean stop: where the arm really is is not known (it may have been
        # cut off mid-motion), so no program starts until a home run has completed
        self.homed = homed
        self.died: str | None = None  # why the loop thread ended, if it did
        self.inputs: dict[int, bool] = {}  # digital inputs as clients set them (all OFF at start)
        self.outputs: dict[int, bool] = {}  # digital outputs as programs set them
        self.actual = arm.reset(tuple(self.hold_q), self.hold_gripper)
        self.idle_every = max(1, round(IDLE_WALL_PERIOD * self.time_scale / self.period))
        # at real time the thread wakes this long before each deadline and spins to it, so the
        # kernel's wake-up and the core's system calls do not make it late (sched.sleep_until);
        # faster than real time (a simulation) it sleeps to the deadline
        self.wake_early = sched.WAKE_EARLY if self.time_scale <= 1.0 else 0.0
        self.tick = 0
        self.next_deadline = float("inf")  # perf_counter time of the next tick (for yielding)
        self.snapshot: dict = {}
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="controller-loop", daemon=True)

    # -- other threads --------------------------------------------------------------------

    def start(self) -> None:
        self._publish_snapshot(None)
        self._thread.start()

    def post(self, name: str, conn: int | None = None, timeout: float = 5.0, **args) -> dict:
        """Ask the loop and wait for its answer (from a connection thread, never the loop)."""
        command = self.post_nowait(name, conn, **args)
        return command.reply.result(timeout=timeout)

    def post_nowait(self, name: str, conn: int | None = None, **args) -> Command:
        """Queue a command; its `reply` future is answered within a tick (or at once with a
        CommandError when the loop is not running, so nobody waits on a dead thread)."""
        command = Command(name, conn, args)
        if self.died is not None:
            raise CommandError("internal", f"the control loop has stopped: {self.died}")
        self.commands.put(command)
        if self.died is not None:  # died between the check and the put
            self._fail_pending()
        return command

    def shutdown(self, timeout: float = 10.0) -> None:
        """Stop a moving arm under control, then end the loop."""
        if self._thread.is_alive():
            try:
                self.post("stop", None, timeout=1.0, reason="controller shutting down")
            except (CommandError, concurrent.futures.TimeoutError):
                pass
            deadline = time.monotonic() + timeout
            while self.active is not None and time.monotonic() < deadline:
                time.sleep(0.01)
        self._stopping.set()
        self._thread.join(timeout=5.0)

    # -- the loop -------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as exc:  # a bug of ours: say so, and answer everyone waiting
            self.died = f"{type(exc).__name__}: {exc}"
            self._fail_pending()
            try:
                self.stream.event("fault", None, reason=f"control loop stopped: {self.died}")
            except Exception:  # noqa: BLE001 - the log may be what failed
                pass

    def _fail_pending(self) -> None:
        while True:
            try:
                command = self.commands.get_nowait()
            except queue.Empty:
                return
            if not command.reply.done():
                command.reply.set_exception(CommandError(
                    "internal", f"the control loop has stopped: {self.died}"))

    def _loop(self) -> None:
        period_wall = self.period / self.time_scale
        early = self.wake_early
        deadline = time.perf_counter()
        while not self._stopping.is_set():
            now = time.perf_counter()
            late = now - deadline
            if late > RESYNC:
                self.stats.resyncs += 1
                deadline = now
                late = 0.0
            self.stats.recent.append(max(late, 0.0))
            self.stats.max_late = max(self.stats.max_late, late)
            self._tick()
            self.stats.ticks += 1
            self.stats.max_work = max(self.stats.max_work, time.perf_counter() - now)
            deadline += period_wall
            self.next_deadline = deadline
            sched.sleep_until(deadline, early)

    def _tick(self) -> None:
        self._drain_commands()
        self.tick += 1
        active = self.active
        if active is None:
            zero = np.zeros_like(self.hold_q)
            q, qd, qdd, grip, line, file = self.hold_q, zero, zero, self.hold_gripper, None, None
        else:
            q, qd, qdd, grip, line, file = self._setpoint(active)
        # The sample at this tick pairs the setpoint of this tick with the arm as measured now,
        # before the setpoint is applied (the state the previous period left), exactly as
        # `robolang run` pairs row k of runtime.sim.simulator.simulate; an arm with `sample`
        # (IdealArm) reports itself instead: it is where the reference is at every sample.
        sample = getattr(self.arm, "sample", None)
        measured = sample(q, grip) if sample is not None else self.actual
        try:
            self.actual = self.arm.step(tuple(q), tuple(qd), tuple(qdd), grip)
        except Exception as exc:  # noqa: BLE001 - the arm failing is a fault, not a crash
            self._fault(f"arm step failed: {type(exc).__name__}: {exc}")
            return
        actual_q = np.asarray(measured.q, dtype=float)
        joint_error = float(np.max(np.abs(actual_q - q)))
        tips = self._tips(active).tip(np.vstack((q, actual_q)))
        tip_error = float(np.linalg.norm(tips[0] - tips[1]))
        if active is not None:
            active.samples += 1
            active.tip_error = tip_error
            active.max_tip_error = max(active.max_tip_error, tip_error)
            active.max_joint_error = max(active.max_joint_error, joint_error)
        if active is not None or self.tick % self.idle_every == 0:
            seq = self.stream.telemetry(active.run_id if active else None, {
                "t": round(measured.time, 6), "wall": round(time.time(), 6), "state": self.state,
                "run": active.run_id if active else None, "file": file, "line": line,
                "tau": round(active.tau, 6) if active else None,
                "rate": round(active.rate, 4) if active else 0.0,
                "q_ref": [round(v, 6) for v in q.tolist()],
                "q": [round(v, 6) for v in actual_q.tolist()],
                "tip_mm": [round(v * 1e3, 3) for v in tips[1].tolist()],
                "tip_error_mm": round(tip_error * 1e3, 4),
                "gripper_ref_mm": round(grip * 1e3, 3),
                "gripper_mm": round(float(measured.gripper) * 1e3, 3),
                **self._wait_telemetry(active)})
            if active is not None and active.first_seq is None:
                active.first_seq = seq
        if active is not None and joint_error > FAULT_ERROR:
            self._fault(f"tracking error {joint_error:.3f} rad exceeds {FAULT_ERROR} rad")
        elif active is not None:
            self._after_sample(active)
        self._publish_snapshot(line, file)

    def _tips(self, a: Active | None):
        """The kinematics that measure the tip: at the run's tool centre point (its TOOL)."""
        tcp = a.trajectory.tcp if a is not None else None
        if tcp is None:
            return self.kinematics
        arm = self._tool_arms.get(tcp)
        if arm is None:
            from kinematics import Arm

            arm = self._tool_arms[tcp] = Arm.from_model(self.robot.with_tool(tcp))
        return arm

    def _setpoint(self, a: Active):
        """The next setpoint of the active run, advancing τ at rate r (held at a WAIT)."""
        if a.deciding is not None or a.halted:
            return self._held(a)
        if a.waiting is not None:
            wait = a.waiting
            if self._wait_over(a):
                self._io_due(a)
            q, qd, qdd, grip, line, file = self._held(a)
            if not a.held_at_point:  # it ended on this tick: still its line
                line, file = wait.line, wait.file
            return q, qd, qdd, grip, line, file
        if a.samples == 0:
            self._io_due(a)
            if a.held_at_point:
                return self._held(a)
            point = a.trajectory.at_tick(0)
            return point.q, point.dq * a.rate, point.ddq, point.gripper, point.line, point.file
        if a.tick is not None and a.rate == 1.0 and a.target == 1.0:
            if a.holding is not None:  # in-position wait: the target again, at rest
                point = a.trajectory.at_tick(a.tick)
                zero = np.zeros_like(point.q)
                return point.q, zero, zero, point.gripper, point.line, point.file
            a.tick += 1
            a.tau = a.tick * self.period
            self._io_due(a)
            if a.held_at_point:
                return self._held(a)
            point = a.trajectory.at_tick(a.tick)
            return point.q, point.dq, point.ddq, point.gripper, point.line, point.file
        a.tick = None
        # the derivatives where this step will go (mid-step): across a piece boundary the
        # next piece's q'' applies, not the ending one's
        here = a.trajectory.at(min(a.tau + 0.5 * a.rate * self.period, a.trajectory.duration))
        rate_dot = scaling.ramp_rate(here.dq, here.ddq, a.rate, a.target, self.max_accel,
                                     previous=a.rate_dot)
        rate, step = scaling.advance(a.rate, rate_dot, a.target, self.period)
        applied = (rate - a.rate) / self.period  # ṙ actually used (less on the last step)
        a.rate, a.rate_dot = rate, applied
        a.tau = min(a.tau + step, a.trajectory.duration, self._next_wait_tau(a))
        self._io_due(a)
        if a.held_at_point:
            return self._held(a)
        point = a.trajectory.at(a.tau)
        qdd = point.ddq * rate * rate + point.dq * applied
        return point.q, point.dq * rate, qdd, point.gripper, point.line, point.file

    # -- digital I/O (docs/io.md) ---------------------------------------------------------

    def _next_wait_tau(self, a: Active) -> float:
        """Program time of the next WAIT (or question at rest) not yet reached: τ stops there."""
        for point in a.trajectory.io[a.io_next:]:
            if isinstance(point, WaitPoint) or (
                    isinstance(point, (ReadPoint, HorizonPoint)) and point.at_rest):
                return point.tick * self.period
        return float("inf")

    def _io_due(self, a: Active) -> None:
        """Apply the I/O points the run has reached, in program order, up to a WAIT that holds."""
        io = a.trajectory.io
        while not a.held_at_point and a.io_next < len(io):
            here = a.tick if a.tick is not None else a.tau / self.period + 1e-9
            point = io[a.io_next]
            if point.tick > here:
                return
            a.io_next += 1
            if isinstance(point, ReadPoint):
                self._read_due(a, point)
            elif isinstance(point, HorizonPoint):
                self._decide(a, point, Start(point.instruction, *self._rest_state(a, point.tick)),
                             "the plan so far", idle=not point.progress)
            elif isinstance(point, OutputPoint):
                changed = self.outputs.get(point.channel, False) != point.on
                self.outputs[point.channel] = point.on
                self.stream.event("output_changed", a.run_id, t=round(self.actual.time, 6),
                                  channel=point.channel, on=point.on, changed=changed,
                                  name=point.name, file=point.file, line=point.line)
            else:
                a.waiting, a.waited = point, 0
                self.stream.event("wait_started", a.run_id, t=round(self.actual.time, 6),
                                  channel=point.channel, on=point.on, timeout_s=point.timeout,
                                  name=point.name, file=point.file, line=point.line,
                                  input=self.inputs.get(point.channel, False))
                if self.inputs.get(point.channel, False) == point.on:
                    self._end_wait(a, "met")
                else:
                    self._prepare(a, point)

    def _wait_over(self, a: Active) -> bool:
        """One more tick of the WAIT holding the arm; True once it has ended as planned."""
        w = a.waiting
        assert w is not None
        if a.intent != "run":
            return False  # paused or stopping: the wait, and its timeout, hold too
        a.waited += 1
        if self.inputs.get(w.channel, False) == w.on:
            return self._end_wait(a, "met")
        if w.timeout is not None and a.waited * self.period >= w.timeout - 1e-9:
            return self._end_wait(a, "timeout")
        return False

    def _end_wait(self, a: Active, outcome: str) -> bool:
        """Report the wait's end; go on past its planned hold when it ended as the program was
        planned (met, or timed out where the plan took the timeout), else stop the run there."""
        w = a.waiting
        assert w is not None
        self.stream.event("wait_ended", a.run_id, t=round(self.actual.time, 6),
                          channel=w.channel, on=w.on, outcome=outcome,
                          waited_s=round(a.waited * self.period, 6), planned=w.outcome,
                          file=w.file, line=w.line)
        expected = "timeout" if w.outcome == "timeout" else "met"
        if w.question is not None:
            a.answers.append(Answer("wait", w.channel, outcome))
        speculation, prepared = a.speculation, a.prepared
        a.speculation = a.prepared = None
        if outcome != expected and w.question is not None and self.on_decision is not None:
            a.waiting = None
            what = f"{describe(w)} {'timed out' if outcome == 'timeout' else 'was met'}"
            if speculation is not None and speculation.replay[-1].value == outcome:
                return self._decide(a, w, speculation.start, what, ahead=(speculation, prepared))
            self._decide(a, w, Start(w.instruction + 1, *self._rest_state(a, w.tick)), what)
            return False
        if outcome != expected:  # a plan with no story to re-plan: stop here (held: a.waiting)
            self._halt(a, f"{describe(w)} timed out after {a.waited * self.period:g} s"
                          if outcome == "timeout" else
                          f"{describe(w)} was met after {a.waited * self.period:g} s, but the "
                          "program was planned with it timing out", hold=False)
            return False
        a.waiting = None
        if a.tick is not None:
            a.tick = w.end_tick
            a.tau = a.tick * self.period
        else:
            a.tau = w.end_tick * self.period
        return True

    def _read_due(self, a: Active, point: ReadPoint) -> None:
        """An input read where the run reached it: the live value, and a decision if the plan
        read the other one."""
        live = self.inputs.get(point.channel, False)
        a.answers.append(Answer("read", point.channel, live))
        if live == point.value:
            return
        what = f"IN[{point.channel}] read {'ON' if live else 'OFF'} at line {point.line}"
        if not point.at_rest:  # braked along the plan: there is nothing else to follow
            self._halt(a, f"{what}, not as planned, where the arm flies by (a ZONE): the rest "
                          "of a program is re-planned only where the arm is at rest (FINE)",
                       hold=False)
            return
        self._decide(a, point, Start(point.instruction, *self._rest_state(a, point.tick)), what)

    def _rest_state(self, a: Active, tick: int) -> tuple[tuple[float, ...], float]:
        point = a.trajectory.at_tick(tick)
        return tuple(float(v) for v in point.q), float(point.gripper)

    def _decide(self, a: Active, point, start: Start, what: str, idle: bool = False,
                ahead: tuple | None = None) -> bool:
        """Hold the arm at rest at `point` and have the rest of the program planned from there
        with the answers the run has had (runtime.controller.live); `ahead`: the speculation
        already asked for this outcome and its answer if it came. True if the run goes on now."""
        if self.on_decision is None:
            self._halt(a, f"{what}: the program goes on past its plan, and nothing re-plans it")
            return False
        if ahead is not None:
            decision, prepared = ahead
            decision = replace(decision, what=what)
        else:
            a.decisions += 1
            decision = Decision(a.run_id, a.decisions, tuple(a.answers), start, point.tick,
                                a.io_next - 1, dict(self.inputs), what, point.line, point.file)
        a.deciding, a.idle_until_input = decision, idle
        a.decided_at = time.perf_counter()
        self.stream.event("decision", a.run_id, t=round(self.actual.time, 6), what=what,
                          serial=decision.serial, line=point.line, file=point.file,
                          waits_for_input=idle, planned_ahead=ahead is not None)
        if ahead is not None:
            if prepared is None:
                return False  # asked while the wait held: its answer comes as a `continue`
            rest, reason = prepared
            return self._take_rest(a, decision, rest, reason)
        if not idle:
            self.on_decision(decision)
        return False

    def _prepare(self, a: Active, w: WaitPoint) -> None:
        """While a WAIT with a TIMEOUT holds the arm, have the rest after its other outcome
        planned, so that outcome goes on without holding the arm again."""
        if w.question is None or w.timeout is None or self.on_decision is None:
            return
        other = "met" if w.outcome == "timeout" else "timeout"
        a.decisions += 1
        a.speculation = Decision(a.run_id, a.decisions,
                                 tuple(a.answers) + (Answer("wait", w.channel, other),),
                                 Start(w.instruction + 1, *self._rest_state(a, w.tick)), w.tick,
                                 a.io_next - 1, dict(self.inputs), f"{describe(w)} ({other})",
                                 w.line, w.file)
        a.prepared = None
        self.on_decision(a.speculation)

    def _halt(self, a: Active, reason: str, hold: bool = True) -> None:
        """Stop the run with `reason` (it ends as `stopped`): held at rest where it is, or with
        `hold=False` ramped down along its plan (or held by the WAIT that stays set)."""
        a.halted, a.end_reason = hold, reason
        a.intent, a.target, a.at_rest_reported = "stop", 0.0, False
        self.state = "stopped"

    def _wait_telemetry(self, a: Active | None) -> dict:
        """A sample taken while a WAIT holds says so: {"wait": {channel, on, s held}}."""
        if a is None or a.waiting is None:
            return {}
        return {"wait": {"channel": a.waiting.channel, "on": a.waiting.on,
                         "s": round(a.waited * self.period, 6)}}

    def _held(self, a: Active):
        """The arm at rest where the run is (at a WAIT: its line); no rate while not running."""
        if a.intent != "run":
            a.rate, a.rate_dot = 0.0, 0.0  # a wait holds the arm still: pause and stop at once
        point = a.trajectory.at_tick(a.tick) if a.tick is not None else a.trajectory.at(a.tau)
        zero = np.zeros_like(point.q)
        line, file = point.line, point.file
        if a.waiting is not None:
            line, file = a.waiting.line, a.waiting.file
        elif a.deciding is not None:
            line, file = a.deciding.line, a.deciding.file
        return point.q, zero, zero.copy(), point.gripper, line, file


    def _in_position(self, a: Active) -> bool:
        """False while a FINE stop holds the run at its target (on the tick grid only: after a
        pause the run follows τ and a stop is not waited for)."""
        if a.holding is None:
            if not a.in_position or a.tick is None or a.tick in a.fine_waited \
                    or a.tick not in a.trajectory.fine_ticks:
                return True
            a.holding, a.hold_start = a.tick, a.samples
            a.fine_waited.add(a.tick)
        band, timeout = self.robot.in_position.band, self.robot.in_position.timeout
        held = (a.samples - a.hold_start) * self.period
        if a.tip_error > band and held < timeout and a.intent == "run":
            return False
        point = a.trajectory.at_tick(a.holding)
        a.wait_count += 1
        a.wait_total += held
        a.wait_timeouts += a.tip_error > band
        if len(a.waits) < MAX_WAITS_LISTED:
            a.waits.append({"line": point.line, "file": point.file, "wait_s": round(held, 6),
                            "in_position": a.tip_error <= band,
                            "tip_error_mm": round(a.tip_error * 1e3, 4)})
        a.holding = None
        return True

    def _after_sample(self, a: Active) -> None:
        if not self._in_position(a):
            return
        done = a.tau >= a.trajectory.duration - 1e-12 if a.tick is None else \
            a.tick >= a.trajectory.ticks
        done = done and not a.held_at_point and a.io_next >= len(a.trajectory.io)
        if done:
            self._finish(a, "completed")
        elif a.rate == 0.0 and a.target == 0.0 and not a.at_rest_reported:
            a.at_rest_reported = True
            if a.intent == "stop":
                self._finish(a, "stopped", a.end_reason)
            else:
                self.stream.event("run_paused", a.run_id, t=round(self.actual.time, 6),
                                  tau=round(a.tau, 6), at_rest=True)
                self.log.update_run(a.run_id, status="paused")

    def _finish(self, a: Active, status: str, reason: str | None = None) -> None:
        point = a.trajectory.at(a.tau) if a.tick is None else a.trajectory.at_tick(a.tick)
        self.hold_q = np.array(point.q, dtype=float) if status != "faulted" else \
            np.asarray(self.actual.q, dtype=float)
        self.hold_gripper = point.gripper
        duration = a.samples * self.period - self.period if a.samples else 0.0
        summary = {"status": status, "duration_s": round(duration, 6), "samples": a.samples,
                   "planned_s": round(a.trajectory.duration, 6),
                   "max_tip_error_mm": round(a.max_tip_error * 1e3, 4),
                   "max_joint_error_rad": round(a.max_joint_error, 6),
                   "in_position_waits": a.waits, "in_position_wait_count": a.wait_count,
                   "in_position_wait_s": round(a.wait_total, 6),
                   "in_position_timeouts": a.wait_timeouts}
        last = self.stream.next_seq - 1
        self.log.update_run(a.run_id, status=status, reason=reason, ended=time.time(),
                            first_seq=a.first_seq, last_seq=last, duration_s=summary["duration_s"],
                            samples=a.samples, max_tip_error_mm=summary["max_tip_error_mm"],
                            max_joint_error_rad=summary["max_joint_error_rad"])
        self.stream.event(f"run_{status}", a.run_id, t=round(self.actual.time, 6), kind=a.kind,
                          reason=reason, **{k: v for k, v in summary.items() if k != "status"})
        self.last_run = {"run": a.run_id, **summary}
        self.active = None
        self.state = {"completed": "idle", "stopped": "stopped", "faulted": "faulted"}.get(
            status, "idle")

    def _fault(self, reason: str) -> None:
        if self.active is not None:
            self._finish(self.active, "faulted", reason)
        else:
            self.hold_q = np.asarray(self.actual.q, dtype=float)
        self.state = "faulted"
        self.stream.event("fault", None, reason=reason)

    def _publish_snapshot(self, line, file=None) -> None:
        a = self.active
        self.snapshot = {
            "state": self.state, "t": round(self.actual.time, 6), "file": file, "line": line,
            "run": None if a is None else {
                "id": a.run_id, "kind": a.kind, "tau": round(a.tau, 6), "rate": round(a.rate, 4),
                "planned_s": round(a.trajectory.duration, 6), "samples": a.samples,
                "bound": a.bound is not None, "bound_by": a.bound, "intent": a.intent},
            "last_run": self.last_run, "q": [round(v, 6) for v in self.actual.q],
            "io": {"inputs_on": channels_on(self.inputs), "outputs_on": channels_on(self.outputs),
                   "waiting": None if a is None or a.waiting is None else {
                       "channel": a.waiting.channel, "on": a.waiting.on,
                       "timeout_s": a.waiting.timeout, "line": a.waiting.line,
                       "file": a.waiting.file, "s": round(a.waited * self.period, 6)}},
            "at_home": self._at_home(), "homed": self.homed}

    def _at_home(self) -> bool:
        return self.active is None and self.homed and bool(
            np.max(np.abs(self.hold_q - np.array(self.robot.home))) < 1e-6)

    # -- commands (loop thread) -----------------------------------------------------------

    def _drain_commands(self) -> None:
        while True:
            try:
                command = self.commands.get_nowait()
            except queue.Empty:
                return
            try:
                result = getattr(self, f"_cmd_{command.name}")(command)
            except CommandError as exc:
                command.reply.set_exception(exc)
            except Exception as exc:  # noqa: BLE001 - a bug of ours must not end the loop
                command.reply.set_exception(CommandError("internal", f"{type(exc).__name__}: {exc}"))
            else:
                command.reply.set_result(result)

    def _cmd_start(self, c: Command) -> dict:
        """Begin a run: `trajectory`, `run_id`, `kind`, `bind`, `homes` (it homes first) in args."""
        if self.active is not None:
            raise CommandError("busy", f"run {self.active.run_id} is {self.state}; stop it first")
        trajectory: Trajectory = c.args["trajectory"]
        kind = c.args.get("kind", "program")
        if not self.homed and kind != "home" and not c.args.get("homes"):
            raise CommandError("not_at_home", "the controller did not stop cleanly last time, "
                               "so where the arm is is not known: home it first (`robolang "
                               "home`, or `robolang send --home`)")
        start = np.array(trajectory.start_q, dtype=float)
        if float(np.max(np.abs(start - self.hold_q))) > 1e-6:
            raise CommandError("not_at_home", "the arm is not where the program starts (home): "
                               "home it first (`robolang home`, or `robolang send --home`)")
        if kind == "home" or c.args.get("homes"):
            self.homed = True  # the run starts by homing: from here on the position is known
        a = Active(c.args["run_id"], kind, trajectory,
                   c.conn if c.args.get("bind", True) else None, self.tick + 1,
                   in_position=bool(c.args.get("in_position", True)))
        self.active = a
        self.state = "running"
        self.log.update_run(a.run_id, status="running", started=time.time(),
                            planned_s=round(trajectory.duration, 6), policy=self.policy)
        seq = self.stream.event("run_started", a.run_id, kind=a.kind,
                                planned_s=round(trajectory.duration, 6),
                                samples=trajectory.ticks + 1, bound=a.bound is not None,
                                bound_by=a.bound, policy=self.policy)
        return {"run_id": a.run_id, "seq": seq, "planned_s": round(trajectory.duration, 6),
                "samples": trajectory.ticks + 1}

    def _cmd_pause(self, c: Command) -> dict:
        a = self._need_active()
        if a.intent != "run":
            raise CommandError("not_running", f"run {a.run_id} is {self.state}")
        self._ramp_down(a, "pause", c.args.get("reason"))
        return {"state": self.state, "run_id": a.run_id}

    def _cmd_resume(self, c: Command) -> dict:
        a = self._need_active()
        if a.intent != "pause":
            raise CommandError("not_paused", f"run {a.run_id} is {self.state}, not paused")
        a.intent, a.target, a.at_rest_reported = "run", 1.0, False
        if a.bound is None and c.args.get("bind", True):
            a.bound = c.conn
        self.state = "running"
        self.log.update_run(a.run_id, status="running")
        self.stream.event("run_resumed", a.run_id, t=round(self.actual.time, 6), conn=c.conn,
                          bound_by=a.bound)
        return {"state": self.state, "run_id": a.run_id}

    def _cmd_stop(self, c: Command) -> dict:
        a = self.active
        if a is None:
            return {"state": self.state, "run_id": None}
        if a.intent != "stop":
            self._ramp_down(a, "stop", c.args.get("reason"))
        return {"state": self.state, "run_id": a.run_id}

    def _cmd_release(self, c: Command) -> dict:
        a = self.active
        if a is not None and a.bound == c.conn:
            a.bound = None
            self.stream.event("run_released", a.run_id, conn=c.conn)
            return {"released": a.run_id}
        return {"released": None}

    def _cmd_link_lost(self, c: Command) -> dict:
        """The connection `conn` is gone: apply the policy if it was bound to the run."""
        a = self.active
        if a is None or a.bound != c.conn or c.conn is None:
            return {"applied": None}
        a.bound = None
        self.stream.event("policy_applied", a.run_id, policy=self.policy,
                          reason=c.args.get("reason"), conn=c.conn)
        if self.policy == "hold" and a.intent == "run":
            self._ramp_down(a, "pause", "link lost (policy hold)")
        elif self.policy == "stop" and a.intent != "stop":
            self._ramp_down(a, "stop", "link lost (policy stop)")
        return {"applied": self.policy}

    def _cmd_set_input(self, c: Command) -> dict:
        """A client sets IN[channel] (the range was checked at the protocol boundary)."""
        channel, on = int(c.args["channel"]), bool(c.args["on"])
        changed = self.inputs.get(channel, False) != on
        self.inputs[channel] = on
        a = self.active
        self.stream.event("input_changed", a.run_id if a else None, t=round(self.actual.time, 6),
                          channel=channel, on=on, changed=changed, conn=c.conn)
        if changed and a is not None and a.deciding is not None and a.idle_until_input \
                and self.on_decision is not None:
            a.idle_until_input = False  # an input changed: the rest may come out otherwise now
            a.deciding = replace(a.deciding, inputs=dict(self.inputs))
            a.decided_at = time.perf_counter()
            self.on_decision(a.deciding)
        waiting = a.waiting if a is not None else None
        return {"channel": channel, "on": on, "changed": changed,
                "inputs_on": channels_on(self.inputs),
                "waiting": None if waiting is None else {"channel": waiting.channel,
                                                         "on": waiting.on, "line": waiting.line}}

    def _cmd_continue(self, c: Command) -> dict:
        """The re-planner's answer to a decision: `rest` (a trajectory from the decision on)
        or `reason` (why there is none: the run stops where it is held)."""
        a, decision = self.active, c.args["decision"]
        rest, reason = c.args.get("rest"), c.args.get("reason")
        if a is not None and a.speculation is not None and a.run_id == decision.run_id \
                and a.speculation.serial == decision.serial:
            a.prepared = (rest, reason)  # the wait still holds: kept for its other outcome
            self.stream.event("rest_prepared", a.run_id, t=round(self.actual.time, 6),
                              serial=decision.serial, what=decision.what, planned=rest is not None)
            return {"applied": False, "prepared": True}
        if a is None or a.run_id != decision.run_id or a.deciding is None \
                or a.deciding.serial != decision.serial:
            return {"applied": False}  # the run ended (stopped) while it was planned
        return {"applied": self._take_rest(a, a.deciding, rest, reason)}

    def _take_rest(self, a: Active, decision: Decision, rest: Trajectory | None,
                   reason: str | None) -> bool:
        """Splice the rest in where the arm is held, or stop the run there with `reason`."""
        latency = time.perf_counter() - a.decided_at
        a.deciding = None
        if rest is None:
            self.stream.event("replan_failed", a.run_id, t=round(self.actual.time, 6),
                              serial=decision.serial, reason=reason)
            self._halt(a, f"{decision.what}: the rest could not be planned: {reason}")
            return False
        a.trajectory = splice(a.trajectory, decision.tick, decision.keep, rest)
        a.io_next = decision.keep
        if a.tick is not None:
            a.tick = decision.tick
        a.tau = decision.tick * self.period
        self.stream.event("replanned", a.run_id, t=round(self.actual.time, 6),
                          serial=decision.serial, latency_s=round(latency, 6),
                          rest_s=round(rest.duration, 6),
                          planned_s=round(a.trajectory.duration, 6))
        return True

    def _need_active(self) -> Active:
        if self.active is None:
            raise CommandError("not_running", f"nothing is running (state {self.state})")
        return self.active

    def _ramp_down(self, a: Active, intent: str, reason: str | None) -> None:
        a.intent, a.target, a.at_rest_reported = intent, 0.0, False
        self.state = "paused" if intent == "pause" else "stopped"
        name = "run_pausing" if intent == "pause" else "run_stopping"
        self.stream.event(name, a.run_id, t=round(self.actual.time, 6), reason=reason,
                          tau=round(a.tau, 6))
