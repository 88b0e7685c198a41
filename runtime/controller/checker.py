"""Checking submitted scripts away from the control loop's interpreter, within a budget.

`check_source` is heavy Python and numpy (tens to hundreds of ms); in the controller's own
process it holds the GIL in long stretches and the control loop misses deadlines by as much
(measured: 100+ ms). So by default the check runs in a worker process and only the finished
trajectory (a pickle of ~0.1-0.4 MB, ~1 ms to load) comes back. `inline=True` checks on the
calling thread: faster to start, for tests that do not measure timing.

A script from a client may be built to cost: every check has a budget of wall time and of the
worker's memory (resident set). A check over budget is refused with `CheckRefused`
(`check_budget`, not `internal`) and its worker is killed at once, so the next submit meets a
fresh worker instead of waiting behind the old check. The worker is a plain child process on
pipes (not a multiprocessing pool, so no resource tracker), and it exits when the controller
does: on end of input, or when it sees its parent gone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

if TYPE_CHECKING:
    from kinematics.robot import RobotModel
    from runtime.motion.check import Checked

    from .trajectory import Trajectory

CHECK_SECONDS = 20.0  # wall-time budget of one check
CHECK_MEMORY = 1024 * 1024 * 1024  # bytes: resident-set budget of the worker during a check
READY_SECONDS = 60.0  # starting a worker: Python, numpy and the language imported
_POLL = 0.05  # s between looks at the worker's time and memory
_HEADER = struct.Struct("!Q")
_ROOT = str(Path(__file__).resolve().parents[2])  # the folder holding the `runtime` package


@dataclass(frozen=True, eq=False)
class Outcome:
    errors: int
    diagnostics: tuple  # JSON-ready dicts (Diagnostic.to_json)
    text: str  # the diagnostics rendered for a human, no colour
    trajectory: Trajectory | None  # when errors == 0


class CheckRefused(Exception):
    """A check stopped for exceeding its budget; `code` is the protocol's error code."""

    code = "check_budget"

    def __init__(self, message: str, *, budget: str) -> None:
        super().__init__(message)
        self.budget = budget  # "time" or "memory"


def check(source: str, filename: str, robot: RobotModel,
          inputs: Mapping[int, bool] | None = None) -> Outcome:
    """The same checker as `robolang check`, and the trajectory the loop will run (one check,
    nothing kept for re-plans: see `Session`)."""
    return Session(robot).check(source, filename, inputs)


class Session:
    """The checks of one process (the worker's, or the controller's own when inline), keeping
    the last accepted program so a live decision plans its rest without checking it again."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._last: tuple[tuple[str, str], Checked] | None = None

    def check(self, source: str, filename: str,
              inputs: Mapping[int, bool] | None = None) -> Outcome:
        """A program that reads inputs is planned with the inputs clients have set, each read
        and each WAIT decided again live when the run gets there (runtime.controller.live)."""
        from .live import plan_live
        from .trajectory import from_plan

        checked = self._checked(source, filename)
        if checked.plan is None or checked.has_errors:
            return _outcome(checked, None)
        if not checked.result.reads_inputs:
            return _outcome(checked, from_plan(checked.plan))
        live = plan_live(checked.result, self.robot, inputs or {})
        return _outcome(live.checked, live.trajectory)

    def rest(self, source: str, filename: str, replay: tuple, inputs: Mapping[int, bool],
             start) -> Outcome:
        """The rest of a live run from a decision (live.plan_live): errors if it cannot be
        planned (a story the submission's check could not enumerate, say)."""
        from .live import plan_live

        checked = self._checked(source, filename)  # checked again only by a fresh worker
        if checked.plan is None or checked.has_errors:
            return _outcome(checked, None)
        live = plan_live(checked.result, self.robot, inputs, replay, start)
        return _outcome(live.checked, live.trajectory)

    def _checked(self, source: str, filename: str) -> Checked:
        """The script checked (as `robolang check` does), the last one that reads inputs kept."""
        from lang.compiler import refuse_includes
        from runtime.motion.check import check_source

        key = (source, filename)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        # A submitted script comes from a client: it may not make the controller read its files.
        checked = check_source(source, filename, self.robot, loader=refuse_includes)
        if checked.plan is not None and not checked.has_errors and checked.result.reads_inputs:
            self._last = (key, checked)
        return checked


def _outcome(checked: Checked, trajectory: Trajectory | None) -> Outcome:
    from lang.render import render

    diagnostics = tuple(d.to_json() for d in checked.diagnostics)
    text = render(checked.diagnostics, checked.sources, format="human", color=False) \
        if checked.diagnostics else ""
    errors = sum(1 for d in checked.diagnostics if d.is_error)
    if checked.has_errors or checked.plan is None or trajectory is None:
        return Outcome(max(errors, 1), diagnostics, text, None)
    return Outcome(0, diagnostics, text, trajectory)


# --- the pipe protocol: one pickle per message, length first ---------------------------------


def _send(stream, value) -> None:
    data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _receive(stream):
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        raise EOFError("the checker process ended")
    (size,) = _HEADER.unpack(header)
    data = stream.read(size)
    if len(data) < size:
        raise EOFError("the checker process ended mid-reply")
    return pickle.loads(data)  # noqa: S301 - from our own child process


def _resident_bytes(pid: int) -> int:
    """The process's resident set (Linux /proc); 0 where it cannot be read."""
    try:
        with open(f"/proc/{pid}/statm", "rb") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


class _Worker:
    """One checker child process, started warm (robot received, language imported)."""

    def __init__(self, robot: RobotModel) -> None:
        env = dict(os.environ)
        env["PYTHONPATH"] = _ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "runtime.controller.checker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, env=env, cwd=_ROOT, close_fds=True)
        stdin, stdout = self.process.stdin, self.process.stdout
        if stdin is None or stdout is None:  # PIPE gives both; kept typed as the streams
            raise OSError("the checker process has no pipes")
        self._stdin, self._stdout = stdin, stdout
        _send(self._stdin, robot)
        self._ready = False

    def ready(self, timeout: float) -> None:
        if not self._ready:
            self._wait(timeout, memory=None)
            _receive(self._stdout)  # "ready"
            self._ready = True

    def ask(self, request: tuple, seconds: float, memory: int) -> Outcome:
        """One request to the worker: ("check", source, filename, inputs) or ("rest", ...)."""
        self.ready(READY_SECONDS)
        _send(self._stdin, request)
        self._wait(seconds, memory)
        reply = _receive(self._stdout)
        if isinstance(reply, BaseException):
            raise reply
        return reply

    def _wait(self, seconds: float, memory: int | None) -> None:
        """Until a reply starts; CheckRefused (after a kill) when the budget runs out first."""
        deadline = time.monotonic() + seconds
        fd = self._stdout.fileno()
        while True:
            readable, _, _ = select.select([fd], [], [], _POLL)
            if readable:
                return
            if memory is not None and _resident_bytes(self.process.pid) > memory:
                self.kill()
                raise CheckRefused(f"the check used more than {memory // (1024 * 1024)} MiB of "
                                   "memory and was stopped", budget="memory")
            if time.monotonic() > deadline:
                self.kill()
                raise CheckRefused(f"the check took longer than {seconds:g} s and was stopped",
                                   budget="time")

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        for stream in (self._stdin, self._stdout):
            try:
                stream.close()
            except OSError:
                pass

    def close(self) -> None:
        try:
            self._stdin.close()  # end of input: the worker exits on its own
            self.process.wait(5.0)
        except (OSError, subprocess.TimeoutExpired):
            pass
        self.kill()


class Checker:
    def __init__(self, robot: RobotModel, inline: bool = False, *, seconds: float | None = None,
                 memory: int | None = None) -> None:
        self.robot, self.inline = robot, inline
        self.seconds = CHECK_SECONDS if seconds is None else seconds
        self.memory = CHECK_MEMORY if memory is None else memory
        self._lock = threading.Lock()  # one check at a time, as the worker is one process
        self._worker: _Worker | None = None if inline else _Worker(robot)
        self._session = Session(robot)  # inline: the checks on the caller's thread

    def ready(self, timeout: float = READY_SECONDS) -> None:
        """Wait for the worker to have imported the language (before the loop starts)."""
        if self._worker is not None:
            with self._lock:
                self._worker.ready(timeout)

    @property
    def worker_pid(self) -> int | None:
        return self._worker.process.pid if self._worker is not None else None

    def check(self, source: str, filename: str, inputs: Mapping[int, bool] | None = None) -> Outcome:
        return self._ask(("check", source, filename, dict(inputs or {})))

    def rest(self, source: str, filename: str, replay: tuple, inputs: Mapping[int, bool],
             start) -> Outcome:
        """The rest of a live run from a decision (Session.rest), within the same budget."""
        return self._ask(("rest", source, filename, tuple(replay), dict(inputs), start))

    def _ask(self, request: tuple) -> Outcome:
        if self.inline:
            return _answer(self._session, request)
        with self._lock:
            worker = self._worker
            if worker is None:  # closed (the controller is shutting down)
                raise RuntimeError("the checker is closed")
            try:
                return worker.ask(request, self.seconds, self.memory)
            except CheckRefused:
                self._worker = _Worker(self.robot)  # the old one is dead: a fresh one, warming
                raise
            except (EOFError, OSError) as exc:  # the worker died (killed, out of memory)
                worker.kill()
                self._worker = _Worker(self.robot)
                raise RuntimeError(f"the checker process died: {exc}") from None

    def close(self) -> None:
        with self._lock:
            if self._worker is not None:
                self._worker.close()
                self._worker = None


# --- the worker's side ---------------------------------------------------------------------------


def _die_with_parent() -> None:
    """Exit when the controller does, even in the middle of a check.

    Not PR_SET_PDEATHSIG: it fires when the *thread* that started the worker ends, and a
    replacement worker is started from a connection's thread, which ends with the connection.
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _serve() -> None:
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the controller
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # nothing else may write into the reply pipe
    try:
        robot = _receive(stdin)
    except EOFError:
        return
    # Warm: one small check imports everything a check needs (the language, kinematics, the
    # planner, scipy), so a submit's budget pays for its script, not for imports.
    session = Session(robot)
    check("HOME\n", "warm.robot", robot)
    _send(stdout, "ready")
    while True:
        try:
            request = _receive(stdin)
        except EOFError:
            return
        try:
            reply: Outcome | RuntimeError = _answer(session, request)
        except Exception as exc:  # noqa: BLE001 - the controller reports it
            reply = RuntimeError(f"{type(exc).__name__}: {exc}")
        _send(stdout, reply)


def _answer(session: Session, request: tuple) -> Outcome:
    kind, *args = request
    if kind == "check":
        return session.check(*args)
    if kind == "rest":
        return session.rest(*args)
    raise ValueError(f"unknown request {kind!r}")


if __name__ == "__main__":  # run as a module: pickles must name runtime.controller.checker
    from runtime.controller.checker import _serve as serve

    serve()
