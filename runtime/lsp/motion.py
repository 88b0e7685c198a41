"""The motion check (reach, paths, timing) in a worker process, so it can be cancelled.

The check is the one `robolang check` runs (runtime.motion.check.check_source). It takes up to
seconds on a long program, so it runs after a pause, outside the server's process: a thread
could not be stopped and would hold the interpreter lock while the user types. When the text
changes the server kills the busy worker and starts a fresh one, which warms up (imports,
robot file) during the next pause. Results come back as picklable data: the diagnostics and a
summary per statement for hover (joints, reach margin, time in the cycle).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import contextlib
import gc
import math
import multiprocessing
import threading
import time
from dataclasses import dataclass, replace

from lang.diagnostics import Diagnostic
from lang.source import SourceFile

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

MAX_TIMES = 5  # executions of one line whose times a hover lists


@dataclass(frozen=True)
class Execution:
    """What one statement does when the arm runs it (its first execution, and when)."""

    kind: str  # the IR instruction: MoveJ, MoveS, MoveC, Home, SetSpeed, Delay, Grip
    target_name: str | None
    position_mm: tuple[float, ...] | None  # Cartesian target as written, resolved
    orientation: str | None
    joints_deg: tuple[float, ...] | None  # where the arm ends up (None: the check failed)
    reach_margin_mm: float | None  # how far the wrist centre is from full stretch
    limit_margin: tuple[int, float] | None  # (joint number, deg) closest to its limit
    times: tuple[tuple[float, float], ...] = ()  # (start, end) s of the first executions
    count: int = 1  # how many times the line runs


@dataclass(frozen=True)
class MotionReport:
    version: int
    diagnostics: tuple[Diagnostic, ...]
    sources: dict[str, SourceFile]
    lines: dict[tuple[str, int, int], Execution]  # statement span (file, start, end) -> summary
    duration: float | None  # s, the whole program (None when it cannot be planned)
    seconds: float  # how long the check took


@dataclass(frozen=True)
class MotionRequest:
    version: int
    text: str
    filename: str
    overlay: dict[str, str]  # open documents by path: INCLUDEs read these first


@contextlib.contextmanager
def gc_paused():
    """No cyclic garbage collection during one check: the trees it builds hold no cycles, and
    with a large live heap (the editor's cached trees) the collector's full passes cost as
    much as the check itself (measured: 1.1 s -> 0.6 s for a 10,000-line language check)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def overlay_loader(overlay: dict[str, str]):
    """An INCLUDE loader that prefers the editor's unsaved text over the file on disk."""
    from lang.compiler import read_bytes

    def load(path: str):
        text = overlay.get(path)
        return text if text is not None else read_bytes(path)
    return load


def run_check(request: MotionRequest, robot: RobotModel) -> MotionReport:
    """Compile and check one document as `robolang check` would; summarise it for hover."""
    from runtime.motion.check import check_source

    started = time.perf_counter()
    with gc_paused():
        checked = check_source(request.text, request.filename, robot,
                               loader=overlay_loader(request.overlay))
        lines = summarize(checked, robot)
    duration = checked.plan.duration if checked.plan is not None else None
    return MotionReport(request.version, checked.diagnostics, dict(checked.sources), lines,
                        duration, time.perf_counter() - started)


def summarize(checked, robot: RobotModel) -> dict[tuple[str, int, int], Execution]:
    from lang import ir

    segments = checked.plan.segments if checked.plan is not None else ()
    period = checked.plan.period if checked.plan is not None else 0.0
    # an instruction's ticks, first to last: a move with a zone is two segments (it, its blend)
    spans: dict[int, tuple[int, int]] = {}
    for seg in segments:
        first, last = spans.get(seg.index, (seg.start_tick, seg.end_tick))
        spans[seg.index] = (min(first, seg.start_tick), max(last, seg.end_tick))
    out: dict[tuple[str, int, int], Execution] = {}
    times: dict[tuple, list] = {}
    counts: dict[tuple, int] = {}
    for index, step in enumerate(checked.steps):
        instruction = step.instruction
        span = instruction.origin.span
        key = (span.file, span.start, span.end)
        counts[key] = counts.get(key, 0) + 1
        if index in spans:
            first, last = spans[index]
            found = times.setdefault(key, [])
            if len(found) < MAX_TIMES:
                found.append((first * period, last * period))
        if key in out:
            continue
        target = getattr(instruction, "target", None)
        position = orientation = None
        if isinstance(target, ir.PoseTarget):
            position = tuple(round(v * 1000, 3) for v in target.position)
            o = target.orientation
            orientation = (f"roll {math.degrees(o.roll):.1f}, pitch {math.degrees(o.pitch):.1f}, "
                           f"yaw {math.degrees(o.yaw):.1f} deg" if isinstance(o, ir.RPY) else
                           f"pitch {math.degrees(o.pitch):.1f}, roll {math.degrees(o.roll):.1f} deg")
        moves = isinstance(instruction, (ir.MoveJ, ir.MoveS, ir.MoveC, ir.Home))
        joints = tuple(math.degrees(v) for v in step.end) if step.ok and moves else None
        out[key] = Execution(type(instruction).__name__, getattr(target, "name", None), position,
                             orientation, joints,
                             reach_margin(robot, step.end) if joints else None,
                             limit_margin(robot, step.end) if joints else None)
    return {key: replace(e, times=tuple(times.get(key, ())), count=counts[key])
            for key, e in out.items()}


def reach_margin(robot: RobotModel, joints) -> float:
    """mm between the wrist centre's distance from the shoulder and the arm's full stretch.

    By the law of cosines on the upper arm (a2) and forearm (a3) with elbow angle q3 (q3 = 0
    is stretched, as kinematics.singularity measures it): |a2 + a3 e^(i q3)|.
    """
    g = robot.geometry
    distance = math.sqrt(max(0.0, g.a2 ** 2 + g.a3 ** 2 + 2 * g.a2 * g.a3 * math.cos(joints[2])))
    return (g.wrist_reach_max - distance) * 1000.0


def limit_margin(robot: RobotModel, joints) -> tuple[int, float]:
    """The joint closest to one of its limits, and how close (deg)."""
    margins = [(min(q - lo, hi - q), k + 1)
               for k, (q, lo, hi) in enumerate(zip(joints, robot.lower, robot.upper))]
    margin, joint = min(margins)
    return joint, math.degrees(margin)


# --- the worker process -----------------------------------------------------------------------


def _serve(connection, robot_path: str | None) -> None:
    """The worker's loop: one request in, one report out, until the pipe closes."""
    from kinematics import load_robot
    import runtime.motion.check  # noqa: F401 - warm up the imports before the first request

    robot = load_robot(robot_path)
    while True:
        try:
            request = connection.recv()
        except (EOFError, OSError):
            return
        if request is None:
            return
        try:
            connection.send(run_check(request, robot))
        except (BrokenPipeError, OSError):
            return


class MotionWorker:
    """A worker process for motion checks; `cancel` kills a busy one and starts another."""

    def __init__(self, robot_path: str | None = None):
        self._context = multiprocessing.get_context("spawn")
        self._robot_path = robot_path
        self._lock = threading.Lock()
        self._busy = False
        self._start()

    def _start(self) -> None:
        parent, child = self._context.Pipe()
        self._process = self._context.Process(target=_serve, args=(child, self._robot_path),
                                              daemon=True, name="robolang-motion-check")
        self._process.start()
        child.close()
        self._connection = parent

    def check(self, request: MotionRequest) -> MotionReport | None:
        """Blocking (call from a thread): the report, or None if cancelled or the worker died."""
        with self._lock:
            connection = self._connection
            self._busy = True
        try:
            connection.send(request)
            return connection.recv()
        except (EOFError, OSError):
            return None
        finally:
            with self._lock:
                self._busy = False
                if connection is not self._connection:  # cancelled: this pipe is ours to close
                    connection.close()

    def cancel(self) -> bool:
        """Stop a check in progress (kill the worker, start a fresh one). True if one ran."""
        with self._lock:
            if not self._busy:
                return False
            self._stop()
            self._start()
            return True

    def _stop(self) -> None:
        process, connection = self._process, self._connection
        process.kill()
        process.join(timeout=5)
        if not self._busy:  # else the thread reading it closes it when it sees the end
            connection.close()

    def close(self) -> None:
        with self._lock:
            try:
                self._connection.send(None)
            except OSError:
                pass
            self._process.join(timeout=1)
            if self._process.is_alive():
                self._stop()
