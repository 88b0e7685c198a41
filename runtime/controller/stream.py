"""Sequence numbers and fan-out: every telemetry sample and event gets the next number, goes to
the log, and to each subscriber's bounded queue, in one short critical section.

One lock makes "seq order = log order = order on every wire". Publishing never blocks: a
subscriber whose queue is full is cut off (it reconnects and catches up from the log), so a
stalled reader can never delay the control loop. A ring of recent frames lets a subscriber
that replayed the log join the live stream without a gap.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable

RING = 8192  # recent frames kept for subscribers joining from the log


@dataclass(eq=False)
class Subscription:
    """A subscriber's live feed: frames go to `out` (bounded); `on_overflow` cuts it off."""

    out: queue.Queue
    on_overflow: Callable[[], None]
    telemetry: bool = True
    every: int = 1
    counter: int = 0
    dead: bool = False

    def offer(self, kind: str, frame: bytes) -> None:
        if self.dead:
            return
        if kind == "telemetry":
            if not self.telemetry:
                return
            self.counter += 1
            if self.every > 1 and (self.counter - 1) % self.every:
                return
        try:
            self.out.put_nowait(frame)
        except queue.Full:
            self.dead = True
            self.on_overflow()


class Stream:
    """Assigns sequence numbers and delivers to the log and the subscribers."""

    def __init__(self, log, first_seq: int) -> None:
        self._log = log
        self._lock = threading.Lock()
        self._next = first_seq
        self._subs: list[Subscription] = []
        self._ring: deque = deque(maxlen=RING)  # (seq, kind, frame)

    @property
    def next_seq(self) -> int:
        return self._next

    def telemetry(self, run_id, fields: dict) -> int:
        return self._emit("telemetry", run_id, None, fields)

    def event(self, type_: str, run_id=None, **fields) -> int:
        return self._emit("event", run_id, type_, fields)

    def _emit(self, kind: str, run_id, type_, fields: dict) -> int:
        with self._lock:
            seq = self._next
            self._next += 1
            if kind == "telemetry":
                message = {"event": "telemetry", "seq": seq, **fields}
            else:
                message = {"event": type_, "seq": seq, "run": run_id, "wall": round(time.time(), 3),
                           **fields}
            body = json.dumps(message, separators=(",", ":"))
            self._log.record(kind, seq, run_id, type_, body)
            frame = body.encode() + b"\n"
            self._ring.append((seq, kind, frame))
            for sub in self._subs:
                sub.offer(kind, frame)
            if any(s.dead for s in self._subs):
                self._subs = [s for s in self._subs if not s.dead]
            return seq

    def attach(self, sub: Subscription, after_seq: int, force: bool = False) -> int | None:
        """Go live from `after_seq` + 1: the ring's frames after it first, then every new one.

        None when the ring no longer reaches back that far (replay more from the log first),
        unless `force`: then from the oldest frame the ring still has.
        """
        with self._lock:
            if after_seq + 1 < self._next:
                oldest = self._ring[0][0] if self._ring else self._next
                if after_seq + 1 < oldest and not force:
                    return None
                for seq, kind, frame in self._ring:
                    if seq > after_seq:
                        sub.offer(kind, frame)
            self._subs.append(sub)
            return self._next

    def detach(self, sub: Subscription) -> None:
        with self._lock:
            sub.dead = True
            self._subs = [s for s in self._subs if s is not sub]
