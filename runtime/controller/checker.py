"""Checking submitted scripts away from the control loop's interpreter.

`check_source` is heavy Python and numpy (tens to hundreds of ms); in the controller's own
process it holds the GIL in long stretches and the control loop misses deadlines by as much
(measured: 100+ ms). So by default the check runs in a worker process and only the finished
trajectory (a pickle of ~0.1-0.4 MB, ~1 ms to load) comes back. `inline=True` checks on the
calling thread: faster to start, for tests that do not measure timing.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import threading
from dataclasses import dataclass

CHECK_TIMEOUT = 60.0  # s


@dataclass(frozen=True, eq=False)
class Outcome:
    errors: int
    diagnostics: tuple  # JSON-ready dicts (Diagnostic.to_json)
    text: str  # the diagnostics rendered for a human, no colour
    trajectory: object | None  # runtime.controller.trajectory.Trajectory when errors == 0


def check(source: str, filename: str, robot) -> Outcome:
    """The same checker as `robolang check`, and the trajectory the loop will run."""
    from lang.compiler import refuse_includes
    from lang.render import render
    from runtime.pipeline import check_source

    from .trajectory import from_plan

    # A submitted script comes from a client: it may not make the controller read its files.
    checked = check_source(source, filename, robot, loader=refuse_includes)
    diagnostics = tuple(d.to_json() for d in checked.diagnostics)
    text = render(checked.diagnostics, checked.sources, format="human", color=False) \
        if checked.diagnostics else ""
    errors = sum(1 for d in checked.diagnostics if d.is_error)
    if checked.has_errors or checked.plan is None:
        return Outcome(max(errors, 1), diagnostics, text, None)
    return Outcome(0, diagnostics, text, from_plan(checked.plan))


def _warm() -> bool:
    import runtime.pipeline  # noqa: F401 - import the language once, before the first submit
    import lang.render  # noqa: F401

    return True


class Checker:
    def __init__(self, robot, inline: bool = False) -> None:
        self.robot, self.inline = robot, inline
        self._lock = threading.Lock()
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._warm = None
        if not inline:
            self._pool = self._new_pool()
            self._warm = self._pool.submit(_warm)

    def ready(self, timeout: float = 60.0) -> None:
        """Wait for the worker to have imported the language (before the loop starts)."""
        if self._warm is not None:
            self._warm.result(timeout)

    def _new_pool(self) -> concurrent.futures.ProcessPoolExecutor:
        return concurrent.futures.ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context("spawn"))

    def check(self, source: str, filename: str) -> Outcome:
        if self.inline:
            return check(source, filename, self.robot)
        with self._lock:
            pool = self._pool
        try:
            return pool.submit(check, source, filename, self.robot).result(CHECK_TIMEOUT)
        except concurrent.futures.process.BrokenProcessPool:
            with self._lock:  # the worker died (killed, out of memory): a fresh one next time
                if self._pool is pool:
                    self._pool = self._new_pool()
            raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
