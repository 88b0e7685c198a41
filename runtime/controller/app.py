"""The controller process put together: log, stream, control loop and server.

`Controller` is what `robolang controller` runs and what the tests start in-process. The
submit and home paths live here because they touch all the parts: record the run, check the
script (on the caller's thread), hand the trajectory to the loop, make the run durable.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import errno
import json
import threading
import time
from dataclasses import dataclass

import numpy as np

from . import sched
from . import trajectory as traj
from .arm import make_arm
from .checker import Checker, CheckRefused
from .lifeline import Lifeline
from .log import LogWriter, recover
from .protocol import ProtocolError
from .replan import LiveRun, Replanner
from .runner import CommandError, Runner
from .server import Limits, Server
from .stream import Stream

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

VERSION = "0.1.0"


@dataclass(frozen=True)
class Options:
    host: str = "127.0.0.1"
    port: int = 0
    db: str = "robolang-controller.db"  # the CLI's default is in the user's state directory
    time_scale: float = 1.0
    link_loss: str = "continue"
    arm: str = "sim"
    heartbeat: float = 1.0  # s: clients ping this often; silence for 3 × this drops them
    client_queue: int = 4096  # frames buffered per client before a slow one is dropped
    inline_check: bool = False  # check scripts on the connection thread, not a worker process
    token: str | None = None  # needed (`auth`) for every command that changes the arm's state
    read_token: str | None = None  # if set, needed for telemetry and history too
    max_connections: int = 2048
    max_buffered: int = 256 << 20  # bytes queued out + partial frames in, all clients together
    frame_timeout: float = 10.0  # s an unfinished frame may take (slowloris)
    lifeline: bool | None = None  # a watchdog that kills our children if we are killed
    # (None: whenever scripts are checked in a worker process)
    front_process: bool = True  # sockets and fan-out in their own process (False: a thread of
    # this one, for tests that patch the front's code in place)
    realtime: bool = True  # the loop's thread in SCHED_FIFO where permitted, at 1 × or slower
    affinity: bool = True  # at 1 × or slower with 2+ cores: a core for the loop's thread alone,
    # the front and our other threads on the others (sched.py says why)


class Controller:
    def __init__(self, robot: RobotModel, options: Options) -> None:
        if options.time_scale <= 0:
            raise ValueError("--time-scale must be positive")
        self.robot, self.options = robot, options
        self.db_path = options.db
        # Listen and lock the log before touching it: a second controller started by mistake
        # on the same port or log must fail without marking the first one's run interrupted.
        self.server = Server(self, options.host, options.port, options.heartbeat,
                             Limits(options.max_connections, options.max_buffered,
                                    options.frame_timeout, options.client_queue),
                             options.token, options.read_token, options.front_process)
        try:
            self._log_lock = _lock_log(options.db)
        except BaseException:
            self.server.close()
            raise
        watchdog = options.lifeline if options.lifeline is not None else not options.inline_check
        self.lifeline = Lifeline.start() if watchdog else None
        self.recovery = recover(options.db)
        self._run_ids = self.recovery.next_run_id
        self._ids_lock = threading.Lock()
        self.log = LogWriter(options.db)
        self.stream = Stream(self.log, self.recovery.next_seq)
        arm = make_arm(options.arm, robot)
        # after an unclean end the arm may have been cut off anywhere: home before a program
        self.runner = Runner(arm, robot, self.stream, self.log, options.time_scale,
                             options.link_loss, options.arm, homed=self.recovery.clean,
                             on_decision=self._decided)
        self.checker = Checker(robot, inline=options.inline_check)
        self.replanner = Replanner(self.checker, self.runner.post_nowait)
        self.started_wall = time.time()
        self.scheduling = sched.Scheduling()  # what the loop's thread asked for and got

    @property
    def address(self) -> tuple[str, int]:
        return self.server.address

    def start(self) -> "Controller":
        r = self.recovery
        self.stream.event("controller_started", version=VERSION, clean_before=r.clean,
                          skipped_seq=list(r.skipped) if r.skipped else None,
                          interrupted=list(r.interrupted), **self.describe())
        for run_id in r.interrupted:
            self.stream.event("run_interrupted", run_id, reason="controller ended during the run")
        self.checker.ready()  # spawning and importing stalls the interpreter: before the loop
        self.runner.start()
        if self.options.time_scale <= 1.0:
            # faster than real time is a simulation: no real-time class or core for it
            if self.options.realtime:
                self.scheduling.promote(self.runner._thread.native_id)
            if self.options.affinity:  # before the front starts: it is told the other cores
                self.scheduling.reserve(self.runner._thread.native_id)
        self.server.start()  # starts the front process
        self.scheduling.helpers()
        if self.lifeline is not None:
            self.lifeline.watch()  # the checker worker, the resource tracker, the front exist now
        return self

    def close(self) -> None:
        """Clean shutdown: no new clients, a moving arm stopped under control, log flushed."""
        self.server.close()
        self.runner.shutdown()
        self.replanner.close()
        self.checker.close()
        self.stream.event("controller_stopped")
        self.log.close(clean=True)
        self._log_lock.close()
        if self.lifeline is not None:
            self.lifeline.close()
        self.scheduling.release()

    def describe(self) -> dict:
        return {"controller": VERSION, "robot": self.robot.name, "arm": self.options.arm,
                "policy": self.options.link_loss, "time_scale": self.options.time_scale,
                "period_s": self.runner.period}

    def status(self) -> dict:
        """This process's half of `status`; the front adds the connections (front.py)."""
        log = self.log
        return {**self.runner.snapshot, **self.describe(), "next_seq": self.stream.next_seq,
                "loop": {**self.runner.stats.summary(), "sched": self.scheduling.loop,
                         "core": self.scheduling.core},
                "fronts_started": self.server.fronts,
                "log": {"backlog": log.backlog, "dropped": log.dropped, "rows": log.rows,
                        "batches": log.batches, "max_commit_ms": round(log.max_commit_s * 1e3, 3)}}

    def _new_run(self, conn, kind: str, filename: str | None, source: str | None) -> int:
        with self._ids_lock:
            run_id = self._run_ids
            self._run_ids += 1
        self.log.insert_run(run_id, kind=kind, filename=filename, source=source,
                            client=conn.name or f"conn {conn.id}", status="submitted",
                            submitted=time.time(), policy=self.options.link_loss)
        self.stream.event("run_submitted", run_id, kind=kind, filename=filename, conn=conn.id,
                          chars=len(source) if source is not None else None)
        return run_id

    def submit(self, conn, source: str, filename: str, bind: bool, home_first: bool,
               files: list | None = None, lines: list | None = None) -> dict:
        table = None
        if files is not None or lines is not None:
            from .bundle import BundleError, LineMap

            try:
                table = LineMap(files, lines, source.count("\n") + 1)
            except BundleError as exc:
                raise ProtocolError("bad_field", str(exc)) from None
        run_id = self._new_run(conn, "program", filename, source)
        try:
            outcome = self.checker.check(source, filename, dict(self.runner.inputs))
        except CheckRefused as exc:  # over its time or memory budget: the worker was killed
            self.log.update_run(run_id, status="refused", ended=time.time(), reason=str(exc))
            self.log.barrier(2.0)
            raise ProtocolError(exc.code, f"{exc}; not run", run_id=run_id,
                                budget=exc.budget) from None
        except Exception as exc:  # noqa: BLE001 - the checker process died
            self.log.update_run(run_id, status="refused", ended=time.time(),
                                reason=f"checker failed: {type(exc).__name__}")
            raise ProtocolError("internal", f"the checker failed: {type(exc).__name__}: {exc}",
                                run_id=run_id) from None
        if self.lifeline is not None:
            self.lifeline.watch()  # the checker may have started a new worker
        diagnostics, text, errors = list(outcome.diagnostics), outcome.text, outcome.errors
        trajectory = outcome.trajectory  # None exactly when there are errors
        if table is not None and diagnostics:  # name the files and lines the operator wrote
            diagnostics, text = table.diagnostics(diagnostics, source)
        if errors or trajectory is None:
            self.log.update_run(run_id, status="refused", ended=time.time(),
                                reason=f"{errors} error(s) in the script",
                                diagnostics=json.dumps(diagnostics))
            self.stream.event("run_refused", run_id, errors=errors)
            self.log.barrier(2.0)
            raise ProtocolError("check_failed", f"the script has {errors} error(s); not run",
                                run_id=run_id, diagnostics=diagnostics, text=text)
        if table is not None:
            trajectory = traj.relocate(trajectory, table.locate)
        self.replanner.track(run_id, LiveRun(source, filename,
                                             table.locate if table is not None else None,
                                             table.diagnostics if table is not None else None))
        if home_first:
            here = np.array(self.runner.hold_q)
            if float(np.max(np.abs(here - np.array(self.robot.home)))) > 1e-6:
                trajectory = traj.concat(traj.home_move(self.robot, here, self.runner.hold_gripper),
                                         trajectory)
        result = self._start(conn, run_id, "program", trajectory, bind, homes=home_first)
        return {**result, "warnings": diagnostics, "text": text}

    def _decided(self, decision) -> None:
        """The loop decided a question otherwise than planned: the rest is planned off its
        thread (replan.py); set as the runner's callback before the replanner exists."""
        self.replanner.request(decision)

    def home(self, conn, bind: bool) -> dict:
        run_id = self._new_run(conn, "home", None, None)
        move = traj.home_move(self.robot, np.array(self.runner.hold_q), self.runner.hold_gripper)
        return self._start(conn, run_id, "home", move, bind)

    def _start(self, conn, run_id: int, kind: str, trajectory, bind: bool,
               homes: bool = False) -> dict:
        try:
            result = self.runner.post("start", conn.id, trajectory=trajectory, run_id=run_id,
                                      kind=kind, bind=bind, homes=homes)
        except CommandError as exc:
            self.log.update_run(run_id, status="rejected", reason=exc.message, ended=time.time())
            self.stream.event("run_rejected", run_id, code=exc.code, reason=exc.message)
            self.log.barrier(2.0)
            raise
        self.log.barrier(2.0)  # the run row is on disk before anyone hears of it
        return result


def _lock_log(path: str):
    """An exclusive lock on `<log>.lock`, held while the controller runs (released on exit,
    even on a crash, by the operating system)."""
    import fcntl

    handle = open(f"{path}.lock", "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise OSError(errno.EBUSY, f"another controller is using the log {path}") from None
    return handle
