"""What the panel knows: the link, the latest sample, the run being shown, recent events.

Fed by the controller link (every telemetry sample and event, in sequence order) and read by
each open page through `delta`. The numbers on the page are always the newest sample; only the
points drawn in the plots are decimated, by program time (at most DRAW_POINTS a run, plus
every new peak of the tracking error, so a spike is never thinned away).
"""

from __future__ import annotations

import asyncio
import collections
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

from .geometry import picture, tips_mm

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

DRAW_POINTS = 1500  # plotted points per run, whatever the telemetry rate
ENDS = {"run_completed": "completed", "run_stopped": "stopped", "run_faulted": "faulted"}
RATE_WINDOW_S = 1.0
OPEN = ("submitted", "running", "pausing", "paused", "stopping")  # run statuses still open
IO_EVENTS = ("input_changed", "output_changed", "wait_started", "wait_ended")


@dataclass
class RunView:
    """One run as the page shows it (mutable: filled in as its events arrive)."""

    id: int
    kind: str = "program"
    filename: str = ""
    source: str | None = None
    status: str = "submitted"
    planned_s: float | None = None
    samples: int | None = None
    policy: str | None = None
    submitted_conn: int | None = None
    holder: int | str | None = None  # conn bound to the run, "unknown", or None (unbound)
    holder_info: dict | None = None  # the controller's `status.run.bound_by` for that conn
    summary: dict = field(default_factory=dict)
    planned_path: list | None = None
    points: list = field(default_factory=list)
    lines: list = field(default_factory=list)  # every source line the run entered, in order
    next_tau: float = -1.0
    max_error: float = -1.0
    version: int = 0

    def meta(self) -> dict:
        return {"id": self.id, "kind": self.kind, "filename": self.filename,
                "source": self.source, "status": self.status, "planned_s": self.planned_s,
                "samples": self.samples, "policy": self.policy, "holder": self.holder,
                "summary": self.summary, "planned_path": self.planned_path}


def point(model, sample: dict) -> list:
    """One plotted point: τ, q_ref (5), q (5), tip (3), tip of q_ref (3), tip error, grippers."""
    ref_tip = tips_mm(model, [sample["q_ref"]])[0]
    return [sample["tau"], *sample["q_ref"], *sample["q"], *sample["tip_mm"], *ref_tip,
            sample["tip_error_mm"], sample["gripper_ref_mm"], sample["gripper_mm"]]


def event_text(event: dict) -> str:
    """A short line for the event list."""
    skip = {"event", "seq", "run", "wall", "t"}
    parts = [f"{k}={v}" for k, v in event.items()
             if k not in skip and v is not None and not isinstance(v, (list, dict))]
    return " ".join(parts)[:160]


class PanelModel:
    def __init__(self, robot: RobotModel, address: str, on_new_run: Callable[[int], None]) -> None:
        self.robot, self.address, self._on_new_run = robot, address, on_new_run
        self.version = 0
        self._wake: asyncio.Future | None = None
        self.io: dict = {"inputs_on": [], "outputs_on": [], "waiting": None}  # digital I/O
        self.link: dict = {"up": False, "address": address, "since": time.time(),
                           "error": "connecting", "conn": None, "hello": None}
        self.status: dict | None = None
        self.latest: dict | None = None
        self.received = 0
        self.last_seq: int | None = None
        self._arrivals: collections.deque = collections.deque()
        self.run: RunView | None = None
        self._submitted: dict[int, dict] = {}  # run_submitted events of runs not started yet
        self.events: collections.deque = collections.deque(maxlen=60)
        self._live_cache: tuple[int, dict | None] = (-1, None)

    # -- change notification --------------------------------------------------------------

    def _touch(self) -> None:
        self.version += 1
        if self._wake is not None and not self._wake.done():
            self._wake.set_result(None)

    async def wait_change(self, version: int, timeout: float) -> None:
        if self.version != version:
            return
        if self._wake is None or self._wake.done():
            self._wake = asyncio.get_running_loop().create_future()
        try:
            await asyncio.wait_for(asyncio.shield(self._wake), timeout)
        except asyncio.TimeoutError:
            pass

    # -- inputs ---------------------------------------------------------------------------

    def set_link(self, up: bool, hello: dict | None, error: str, access=None) -> None:
        shown = access.to_json() if access is not None else self.link.get("access")
        if up != self.link["up"] or error != self.link["error"] or shown != self.link.get(
                "access"):
            since = time.time() if up != self.link["up"] else self.link["since"]
            self.link = {"up": up, "address": self.address, "since": since, "error": error,
                         "conn": hello.get("conn") if hello else None,
                         "hello": hello or self.link["hello"], "access": shown}
            self._touch()

    def set_status(self, status: dict) -> None:
        self.status = status
        if isinstance(status.get("io"), dict):  # an older controller has no `io`
            self.io = status["io"]
        run = self.run
        if run is not None and status.get("run") and status["run"].get("id") == run.id:
            if "bound_by" in status["run"]:  # the controller names the holder: take it
                info = status["run"]["bound_by"]
                holder = info.get("conn") if info else None
            else:  # an older controller: only bound or not (who, from the events seen)
                info, bound = run.holder_info, status["run"].get("bound")
                holder = run.holder if bound else None
                if bound and holder is None:
                    holder = "unknown"
            if (holder, info) != (run.holder, run.holder_info):
                run.holder, run.holder_info = holder, info
                run.version += 1
        self._touch()

    def on_event(self, event: dict) -> None:
        seq = event.get("seq")
        if isinstance(seq, int):
            self.last_seq = seq
        kind = event.get("event")
        if kind == "telemetry":
            self._telemetry(event)
        elif kind != "hello":
            self._other(kind, event)
        self._touch()

    def _telemetry(self, sample: dict) -> None:
        self.latest = sample
        self.received += 1
        now = time.monotonic()
        self._arrivals.append(now)
        while self._arrivals and self._arrivals[0] < now - RATE_WINDOW_S:
            self._arrivals.popleft()
        run_id = sample.get("run")
        if run_id is None:
            return
        run = self._run(run_id)
        line = sample.get("line")
        if line is not None and (not run.lines or run.lines[-1] != line):
            run.lines.append(line)  # a line shorter than a page update is still shown as run
        tau, err = sample.get("tau", 0.0), sample.get("tip_error_mm", 0.0)
        if tau >= run.next_tau or err > run.max_error:
            run.points.append(point(self.robot, sample))
            step = max(self.robot.controller_period,
                       (run.planned_s or 0.0) / DRAW_POINTS)
            if tau >= run.next_tau:
                run.next_tau = tau + step
            run.max_error = max(run.max_error, err)
        if run.status == "submitted":  # its start was not seen (the panel came later)
            run.status = sample.get("state", "running")
            run.version += 1

    def _run(self, run_id: int) -> RunView:
        if self.run is None or self.run.id != run_id:
            self.run = RunView(run_id)
            self._on_new_run(run_id)
        return self.run

    def _other(self, kind: str | None, event: dict) -> None:  # None: a message with no kind
        self.events.append({"seq": event.get("seq"), "event": kind, "run": event.get("run"),
                            "wall": event.get("wall"), "text": event_text(event)})
        if kind in IO_EVENTS:
            self._io_event(kind, event)
        run_id = event.get("run")
        if run_id is None or kind in ("client_connected", "client_lost"):
            return
        if kind == "run_submitted":  # shown once it starts: a refused or rejected (busy)
            self._submitted[run_id] = event  # submission never replaces the run on show
            while len(self._submitted) > 20:
                self._submitted.pop(next(iter(self._submitted)))
            return
        run = self._run(run_id) if kind == "run_started" else self.run
        if run is None or run.id != run_id:
            return
        if kind == "run_started":
            submitted = self._submitted.pop(run_id, {})
            run.filename = submitted.get("filename", run.filename)
            run.submitted_conn = submitted.get("conn")
            run.kind, run.status = event.get("kind", run.kind), "running"
            run.planned_s, run.samples = event.get("planned_s"), event.get("samples")
            run.policy = event.get("policy")
            run.holder = event["bound_by"] if "bound_by" in event else (
                run.submitted_conn if event.get("bound") else None)
        elif kind == "replanned":  # a live decision changed the rest (docs/io.md)
            run.planned_s = event.get("planned_s", run.planned_s)
        elif kind == "run_resumed":
            run.status = "running"
            if "bound_by" in event:
                run.holder = event["bound_by"]
            elif run.holder is None:
                run.holder = event.get("conn")
        elif kind == "run_released":
            run.holder = None
        elif kind in ("run_pausing", "run_paused", "run_stopping"):
            run.status = kind.removeprefix("run_")  # pausing, paused (at rest), stopping
        elif kind == "policy_applied":
            run.holder = None
        elif kind in ENDS:
            run.status, run.holder = ENDS[kind], None
            run.summary = {k: event.get(k) for k in (
                "reason", "duration_s", "samples", "planned_s", "max_tip_error_mm",
                "max_joint_error_rad")}
        elif kind == "run_interrupted":
            run.status, run.holder = "interrupted", None
        run.version += 1

    def _io_event(self, kind: str, event: dict) -> None:
        """The I/O strip follows the events at once (the status poll confirms it later)."""
        lamps = {key: set(self.io.get(key) or []) for key in ("inputs_on", "outputs_on")}
        io: dict[str, Any] = {key: sorted(on) for key, on in lamps.items()}
        io["waiting"] = self.io.get("waiting")
        channel = event.get("channel")
        if kind in ("input_changed", "output_changed") and isinstance(channel, int):
            key = "inputs_on" if kind == "input_changed" else "outputs_on"
            on = lamps[key] - {channel}
            io[key] = sorted(on | ({channel} if event.get("on") else set()))
        elif kind == "wait_started":
            io["waiting"] = {k: event.get(k) for k in ("channel", "on", "timeout_s", "line",
                                                        "file", "name")}
        elif kind == "wait_ended":
            io["waiting"] = None
        self.io = io

    def set_run_details(self, run_id: int, details: dict, planned_path: list | None) -> None:
        run = self.run
        if run is None or run.id != run_id:
            return
        run.source = details.get("source")
        run.filename = details.get("filename") or run.filename
        run.kind = details.get("kind") or run.kind
        if run.planned_s is None:
            run.planned_s = details.get("planned_s")
        run.planned_path = planned_path
        run.version += 1
        self._touch()

    # -- outputs --------------------------------------------------------------------------

    def rate_hz(self) -> float:
        if len(self._arrivals) < 2:
            return 0.0
        span = self._arrivals[-1] - self._arrivals[0]
        return (len(self._arrivals) - 1) / span if span > 0 else 0.0

    def live(self) -> dict | None:
        """The newest sample with the tool's pose and the arm's picture (computed once per
        change, shared by every page)."""
        version, cached = self._live_cache
        if version == self.version:
            return cached
        sample = self.latest
        out = None
        if sample is not None:
            arm = picture(self.robot, sample["q"], sample.get("gripper_mm", 0.0))
            out = {**sample, "pitch_deg": arm.pitch_deg, "roll_deg": arm.roll_deg,
                   "q_deg": [round(math.degrees(v), 4) for v in sample["q"]],
                   "q_ref_deg": [round(math.degrees(v), 4) for v in sample["q_ref"]],
                   "frames_mm": arm.frames_mm, "fingers_mm": arm.fingers_mm}
        self._live_cache = (self.version, out)
        return out

    def holder_text(self) -> str:
        run = self.run
        if run is None or run.status not in OPEN:
            return "no open run"
        holder = run.holder
        if holder is None:
            return "nobody (the run is not bound to any link)"
        if holder == "unknown":
            return "a client this panel did not see bind it"
        mine = holder == self.link.get("conn")
        clients = {c.get("conn"): c for c in (self.status or {}).get("clients", [])}
        info = run.holder_info if (run.holder_info or {}).get("conn") == holder else None
        who = info or clients.get(holder, {})
        name = who.get("client") or "unnamed client"
        where = f" at {who['peer']}" if who.get("peer") else ""
        return f"this panel (conn {holder})" if mine else f"conn {holder}: {name}{where}"

    def delta(self, cursor: dict) -> dict:
        """What a page that has seen `cursor` needs now; updates the cursor."""
        message: dict = {"type": "update", "version": self.version, "link": self.link,
                         "live": self.live(), "holder": self.holder_text(),
                         "stats": {"received": self.received, "last_seq": self.last_seq,
                                   "rate_hz": round(self.rate_hz(), 1)},
                         "status": _status_view(self.status), "io": self.io}
        run = self.run
        if run is not None:
            if cursor.get("run") != run.id:
                cursor.update(run=run.id, points=0, lines=0, run_version=-1)
                message["reset"] = True
            if cursor["run_version"] != run.version:
                message["run"] = run.meta()
                cursor["run_version"] = run.version
            message["points"] = run.points[cursor["points"]:]
            cursor["points"] = len(run.points)
            message["lines"] = run.lines[cursor["lines"]:]
            cursor["lines"] = len(run.lines)
        last = cursor.get("event_seq", -1)
        message["events"] = [e for e in self.events if (e["seq"] or 0) > last]
        if self.events:
            cursor["event_seq"] = max(last, self.events[-1]["seq"] or 0)
        return message


def _status_view(status: dict | None) -> dict | None:
    if status is None:
        return None
    keep = ("state", "policy", "arm", "time_scale", "period_s", "at_home", "homed", "last_run",
            "clients", "next_seq", "controller")
    return {k: status.get(k) for k in keep}
