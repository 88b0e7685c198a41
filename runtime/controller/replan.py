"""The re-planner: plans the rest of a live run when the loop has decided a question otherwise.

The loop (runner.py) must never wait, so a decision is queued here from its thread and planned
on this one, by the checker (in its worker process, within its budget: checker.py); the answer
goes back to the loop as a `continue` command, which splices the rest in where the arm is held
(runtime.controller.live). A rest that cannot be planned stops the run there, with the reason.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import queue
import threading
from dataclasses import dataclass

if TYPE_CHECKING:
    from .checker import Checker
    from .live import Decision


@dataclass(frozen=True)
class LiveRun:
    source: str
    filename: str
    locate: Callable[[int], tuple[str, int]] | None = None  # a bundle's line map (bundle.py)
    diagnostics: Callable[[list, str], tuple[list, str]] | None = None  # same, for findings


class Replanner:
    def __init__(self, checker: Checker, post: Callable[..., object]) -> None:
        self.checker = checker
        self._post = post  # Runner.post_nowait
        self._runs: dict[int, LiveRun] = {}
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._serve, name="replanner", daemon=True)
        self._thread.start()

    def track(self, run_id: int, run: LiveRun) -> None:
        """The submitted program of run `run_id` (only the latest run can be live)."""
        self._runs = {run_id: run}

    def request(self, decision: Decision) -> None:
        """From the loop's thread: never blocks."""
        self._queue.put(decision)

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join(10.0)

    def _serve(self) -> None:
        while True:
            decision = self._queue.get()
            if decision is None:
                return
            self._answer(decision)

    def _answer(self, decision: Decision) -> None:
        from .trajectory import relocate

        run = self._runs.get(decision.run_id)
        rest, reason = None, None
        if run is None:
            reason = "the controller does not have this run's program"
        else:
            try:
                outcome = self.checker.rest(run.source, run.filename, decision.replay,
                                            decision.inputs, decision.start)
            except Exception as exc:  # noqa: BLE001 - over budget, or the worker died
                reason = f"{type(exc).__name__}: {exc}"
            else:
                if outcome.trajectory is None:
                    reason = _first_error(run, outcome.diagnostics)
                else:
                    rest = outcome.trajectory
                    if run.locate is not None:
                        rest = relocate(rest, run.locate)
        try:
            if rest is not None:
                self._post("continue", None, decision=decision, rest=rest)
            else:
                self._post("continue", None, decision=decision, reason=reason)
        except Exception:  # noqa: BLE001 - the loop has stopped: nothing is held any more
            pass


def _first_error(run: LiveRun, diagnostics: tuple) -> str:
    """`E056 at cell.robot:9: WAIT for IN[3] ON timed out after 2 s (in pass i = 2 of FOR at
    cell.robot:4:1)`: the first error as the operator wrote it, with its call and loop chain."""
    from lang import ir
    from lang.render import frame_text
    from lang.source import Span

    found = list(diagnostics)
    if run.diagnostics is not None and found:
        found, _ = run.diagnostics(found, run.source)
    for d in found:
        if d.get("severity") == "error":
            span = d.get("span") or {}
            where = f" at {span.get('file')}:{span.get('line')}" if span else ""
            chain = [frame_text(ir.Frame(f["kind"], f["name"], Span(**f["span"]), f["iteration"]))
                     for f in reversed(d.get("chain") or [])]
            steps = f" ({'; '.join(chain)})" if chain else ""
            return f"{d.get('code')}{where}: {d.get('message')}{steps}"
    return "its check found errors"
