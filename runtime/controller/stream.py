"""Sequence numbers and fan-out: every telemetry sample and event gets the next number, goes to
the log and to the front process, in one short critical section.

One lock makes "seq order = log order = order on every wire". Publishing costs the same with
no subscriber or a thousand: the control loop numbers, encodes and logs each frame once, then
hands it to the channel (`Outbox.frame`: one non-blocking write). The front process copies it
to the subscribers (`Fanout`), so no watcher costs the loop's process anything. A subscriber
whose buffer is full is cut off (it reconnects and catches up from the log). A ring of recent
frames lets a subscriber that replayed the log join the live stream without a gap.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable

from .channel import Outbox, pack_frame

RING = 8192  # recent frames kept for subscribers joining from the log


@dataclass(eq=False)
class Subscription:
    """A subscriber's feed. `push(frame) -> bool` queues to its connection without blocking
    (False: the connection is over its limits and being dropped)."""

    push: Callable[..., bool]  # (bytes, frames=1) -> queued
    telemetry: bool = True
    every: int = 1
    min_seq: int = 0  # nothing numbered below this is delivered (a from_seq beyond the end)
    cursor: int = -1  # the last seq considered: a frame at or below it was already handled
    counter: int = 0
    dead: bool = False

    def offer(self, seq: int, kind: str, frame: bytes) -> None:
        """Deliver one frame, once, in order (frames at or below the cursor are skipped)."""
        if self.dead or seq <= self.cursor:
            return
        self.cursor = seq
        if seq < self.min_seq:
            return
        if kind == "telemetry":
            if not self.telemetry:
                return
            self.counter += 1
            if self.every > 1 and (self.counter - 1) % self.every:
                return
        if not self.push(frame):
            self.dead = True


class Stream:
    """Assigns sequence numbers and delivers to the log and to the front (`connect`)."""

    def __init__(self, log, first_seq: int) -> None:
        self._log = log
        self._lock = threading.Lock()
        self._next = first_seq
        self._out: Outbox | None = None

    @property
    def next_seq(self) -> int:
        return self._next

    def connect(self, outbox: Outbox | None, first: Callable[[int], bytes] | None = None) -> None:
        """Send every frame from now on to `outbox` (None: to no front), after `first(next_seq)`
        (the front's configuration, which tells it where the numbering stands)."""
        with self._lock:
            if outbox is not None and first is not None:
                outbox.put(first(self._next))
            self._out = outbox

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
            if self._out is not None:
                self._out.frame(seq, pack_frame(seq, kind, body.encode() + b"\n"))
        return seq


class Fanout:
    """The front's copy of the stream: the ring, the subscribers, the frames not yet fanned out.

    Frames arrive from the channel in sequence order (`add`); the front's I/O thread copies
    them to the subscribers in batches (`fan_out`); replays join with `attach`.
    """

    def __init__(self, next_seq: int) -> None:
        self._lock = threading.Lock()
        self._next = next_seq
        self._subs: list[Subscription] = []  # replaced, never mutated: fan_out reads it unlocked
        self._ring: deque = deque(maxlen=RING)  # (seq, kind, frame)
        self._pending: deque = deque()  # received, not yet fanned out

    @property
    def next_seq(self) -> int:
        return self._next

    @property
    def has_pending(self) -> bool:
        return bool(self._pending)

    @property
    def subscribers(self) -> int:
        return len(self._subs)

    def add(self, seq: int, kind: str, frame: bytes) -> None:
        with self._lock:
            self._next = seq + 1
            item = (seq, kind, frame)
            self._ring.append(item)
            if self._subs:
                self._pending.append(item)

    def gap(self, first: int, last: int) -> list["Subscription"]:
        """Frames `first`..`last` never reached this process: the live subscribers cannot have
        them (returned, to be cut off: they resubscribe from the log), and the ring, which
        must hold no hole, starts again after them."""
        with self._lock:
            self._next = max(self._next, last + 1)
            self._ring.clear()
            self._pending.clear()
            cut, self._subs = self._subs, []
        for sub in cut:
            sub.dead = True
        return cut

    def fan_out(self) -> int:
        """Copy the pending frames to every subscriber (the front's I/O thread); how many.

        A subscriber that takes everything from here on gets the whole batch as one chunk
        (one queue entry, one write), so the cost grows with watchers, not watchers × frames.
        """
        batch = []
        pending = self._pending
        while pending:
            try:
                batch.append(pending.popleft())
            except IndexError:
                break
        if not batch:
            return 0
        first, last = batch[0][0], batch[-1][0]
        joined = None
        for sub in self._subs:
            if sub.dead:
                continue
            if sub.every == 1 and sub.telemetry and sub.cursor < first and sub.min_seq <= first:
                if joined is None:
                    joined = b"".join(item[2] for item in batch)
                sub.cursor = last
                if not sub.push(joined, len(batch)):
                    sub.dead = True
                continue
            for item in batch:
                sub.offer(*item)
        if any(s.dead for s in self._subs):
            with self._lock:
                self._subs = [s for s in self._subs if not s.dead]
        return len(batch)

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
                        sub.offer(seq, kind, frame)
            sub.cursor = max(sub.cursor, self._next - 1)
            self._subs = self._subs + [sub]
            return self._next

    def detach(self, sub: Subscription) -> None:
        with self._lock:
            sub.dead = True
            self._subs = [s for s in self._subs if s is not sub]
