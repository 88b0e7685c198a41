"""A run's digital I/O as data: when each output changed, when each wait held and why it ended.

Taken from the plan (its SetOutput and WaitInput segments, in program order), so the summary,
the exports and the plots all show the same events at the same ticks. A program without I/O has
no trace (`io_trace` returns None), which is how every output stays byte-identical for it.
Times are on the plan's tick grid: an output set at tick k reads ON from sample k on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lang import ir


@dataclass(frozen=True)
class OutputEvent:
    tick: int
    channel: int
    on: bool
    index: int  # instruction index in the program
    name: str | None = None


@dataclass(frozen=True)
class WaitSpan:
    start_tick: int
    ticks: int  # how long it held the arm, on the tick grid
    channel: int
    on: bool
    timeout: float | None
    outcome: str  # "met", "timeout" or "assumed"
    index: int
    name: str | None = None

    @property
    def end_tick(self) -> int:
        return self.start_tick + self.ticks


@dataclass(frozen=True)
class IoTrace:
    outputs: tuple[OutputEvent, ...]
    waits: tuple[WaitSpan, ...]
    period: float

    @property
    def output_channels(self) -> tuple[int, ...]:
        return tuple(sorted({e.channel for e in self.outputs}))

    @property
    def input_channels(self) -> tuple[int, ...]:
        return tuple(sorted({w.channel for w in self.waits}))

    def output_states(self, tick: np.ndarray) -> np.ndarray:
        """(n, channels) 0/1: each used output at the given ticks (the last SET at or before)."""
        tick = np.asarray(tick, dtype=np.int64)
        channels = self.output_channels
        out = np.zeros((tick.size, len(channels)), dtype=np.uint8)
        for column, channel in enumerate(channels):
            events = [e for e in self.outputs if e.channel == channel]
            at = np.array([e.tick for e in events], dtype=np.int64)
            value = np.array([0] + [int(e.on) for e in events], dtype=np.uint8)
            out[:, column] = value[np.searchsorted(at, tick, side="right")]
        return out

    def waiting_on(self, instruction: np.ndarray) -> np.ndarray:
        """(n,) the input channel each sample waits on (0: not waiting), from its instruction."""
        instruction = np.asarray(instruction, dtype=np.int64)
        if not self.waits:
            return np.zeros(instruction.size, dtype=np.int64)
        table = np.zeros(max(max(w.index for w in self.waits), int(instruction.max(initial=0))) + 2,
                         dtype=np.int64)
        for w in self.waits:
            table[w.index] = w.channel
        return table[np.clip(instruction, -1, table.size - 2)]

    def waiting_at(self, tick: np.ndarray) -> np.ndarray:
        """(n,) the input channel waited on at each tick (0: none): a wait holds the samples
        after its start, to its end (what `waiting_on` says from the instructions)."""
        tick = np.asarray(tick, dtype=np.int64)
        out = np.zeros(tick.size, dtype=np.int64)
        for w in self.waits:
            out[(tick > w.start_tick) & (tick <= w.end_tick)] = w.channel
        return out

    def event_arrays(self) -> dict[str, np.ndarray]:
        """One row per output change (set_*) and per wait (wait_*), as the .npz files hold them."""
        waits = self.waits
        return {"set_time": np.array([e.tick * self.period for e in self.outputs], dtype=float),
                "set_channel": np.array([e.channel for e in self.outputs], dtype=np.int64),
                "set_on": np.array([e.on for e in self.outputs], dtype=bool),
                "wait_start": np.array([w.start_tick * self.period for w in waits], dtype=float),
                "wait_seconds": np.array([w.ticks * self.period for w in waits], dtype=float),
                "wait_channel": np.array([w.channel for w in waits], dtype=np.int64),
                "wait_on": np.array([w.on for w in waits], dtype=bool),
                "wait_timeout": np.array([np.nan if w.timeout is None else w.timeout
                                          for w in waits], dtype=float),
                "wait_outcome": np.array([w.outcome for w in waits], dtype="<U7")}

    def to_json(self, where=None) -> dict:
        """The `robolang.io` section of the JSON export (file/line from a Provenance)."""
        def source(index: int) -> dict:
            if where is None:
                return {}
            return {"file": int(where.file[index]), "line": int(where.line[index])}

        return {
            "outputs": [{"time_s": e.tick * self.period, "channel": e.channel, "on": e.on,
                         "name": e.name, **source(e.index)} for e in self.outputs],
            "waits": [{"start_s": w.start_tick * self.period, "seconds": w.ticks * self.period,
                       "channel": w.channel, "on": w.on, "timeout_s": w.timeout,
                       "outcome": w.outcome, "name": w.name, **source(w.index)}
                      for w in self.waits]}


def io_trace(plan) -> IoTrace | None:
    """The plan's I/O, or None for a program without SET or WAIT."""
    outputs, waits = [], []
    for segment in plan.segments:
        instruction = segment.instruction
        if isinstance(instruction, ir.SetOutput):
            outputs.append(OutputEvent(segment.start_tick, instruction.channel, instruction.on,
                                       segment.index, instruction.name))
        elif isinstance(instruction, ir.WaitInput):
            waits.append(WaitSpan(segment.start_tick, segment.ticks, instruction.channel,
                                  instruction.on, instruction.timeout, instruction.outcome,
                                  segment.index, instruction.name))
    if not outputs and not waits:
        return None
    return IoTrace(tuple(outputs), tuple(waits), plan.period)


def from_json(section: dict, period: float) -> IoTrace:
    """An IoTrace read back from a JSON export's `robolang.io` (instruction indices unknown: -1)."""
    outputs = tuple(OutputEvent(round(float(e["time_s"]) / period), int(e["channel"]), bool(e["on"]),
                                -1, e.get("name")) for e in section.get("outputs", ()))
    waits = tuple(WaitSpan(round(float(w["start_s"]) / period), round(float(w["seconds"]) / period),
                           int(w["channel"]), bool(w["on"]), w.get("timeout_s"),
                           str(w.get("outcome", "assumed")), -1, w.get("name"))
                  for w in section.get("waits", ()))
    return IoTrace(outputs, waits, period)


def from_npz(arrays: dict, period: float) -> IoTrace | None:
    """An IoTrace read back from a dry-run .npz export's set_* and wait_* arrays (None: none)."""
    if "set_time" not in arrays or "wait_start" not in arrays:
        return None
    outputs = tuple(OutputEvent(round(float(t) / period), int(c), bool(on), -1)
                    for t, c, on in zip(arrays["set_time"], arrays["set_channel"], arrays["set_on"]))
    waits = tuple(WaitSpan(round(float(t) / period), round(float(d) / period), int(c), bool(on),
                           None if np.isnan(limit) else float(limit), str(outcome), -1)
                  for t, d, c, on, limit, outcome in zip(
                      arrays["wait_start"], arrays["wait_seconds"], arrays["wait_channel"],
                      arrays["wait_on"], arrays["wait_timeout"], arrays["wait_outcome"]))
    return IoTrace(outputs, waits, period)


def from_columns(outputs: dict[int, np.ndarray], wait_in: np.ndarray, period: float) -> IoTrace:
    """An IoTrace read back from a CSV export's `out_<n>` and `wait_in` columns: output changes
    from the columns' edges, waits from runs of samples waiting (their outcome is not in a CSV:
    ""; a wait that held 0 s has no sample and is not seen)."""
    events = []
    for channel, column in outputs.items():
        values = np.concatenate(([0], (np.asarray(column) > 0.5).astype(np.int8)))
        for k in np.flatnonzero(np.diff(values)):
            events.append(OutputEvent(int(k), channel, bool(values[k + 1]), -1))
    events.sort(key=lambda e: (e.tick, e.channel))
    waits = []
    waiting = np.asarray(wait_in, dtype=np.int64)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], waiting, [0]))))
    for a, b in zip(edges[:-1], edges[1:]):
        if waiting[a] != 0:
            start = max(int(a) - 1, 0)  # sample 0 is the start itself, not a held sample
            waits.append(WaitSpan(start, int(b) - 1 - start, int(waiting[a]), True, None, "", -1))
    return IoTrace(tuple(events), tuple(waits), period)


def signal(kind: str, channel: int, on: bool | None = None, name: str | None = None) -> str:
    """`OUT[1]`, `IN[3] ON`, or `valve (OUT[1])` for a named signal."""
    text = f"{kind}[{channel}]"
    if name:
        text = f"{name} ({text})"
    return text if on is None else f"{text} {'ON' if on else 'OFF'}"
