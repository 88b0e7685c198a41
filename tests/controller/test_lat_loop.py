"""Issue 11, "the control loop must never wait on clients": what the loop's thread does per
tick does not depend on how many watch, and the loop gets a core of its own.

No wall time is asserted: the loop's work is counted (system calls and bytes made on its
thread per frame), and the core split is checked with sched_setaffinity mocked or read back.
"""

from __future__ import annotations

import os
import selectors
import sys
import threading
import time

import pytest

from runtime.controller import front as front_module
from runtime.controller import sched
from runtime.controller.client import Client

from ctl_helpers import raw_socket, wait_status

MOVE = "SPEED 100\nMOVEJ JOINTS(30, 90, -90, -60, 0)\nHOME\n"
LINUX = sys.platform.startswith("linux")


def _wait(predicate, timeout: float = 30.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


class _Drain:
    """Raw subscribers whose frames are read and dropped (by a thread of the test), so none
    falls behind and is cut off while the loop's work is counted."""

    def __init__(self, ctl, count: int) -> None:
        self.socks = []
        self.sel = selectors.DefaultSelector()
        for _ in range(count):
            sock = raw_socket(ctl)
            sock.sendall(b'{"id": 1, "cmd": "subscribe"}\n')
            sock.setblocking(False)
            self.sel.register(sock, selectors.EVENT_READ)
            self.socks.append(sock)
        self.frames = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            for key, _ in self.sel.select(0.05):
                try:
                    self.frames += key.fileobj.recv(1 << 20).count(b"\n")
                except (BlockingIOError, OSError):
                    pass

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        for sock in self.socks:
            sock.close()


def _loop_writes_per_frame(ctl, watchers: int, monkeypatch) -> dict:
    """Run MOVE with `watchers` live subscribers; the os.write calls and bytes the loop's
    thread made, per frame it published."""
    drain = _Drain(ctl, watchers) if watchers else None
    try:
        with Client(*ctl.address, timeout=30) as client:
            _wait(lambda: client.request("status")["subscribers"] >= watchers, what="subscribers")
            loop = ctl.runner._thread.ident
            counted = {"calls": 0, "bytes": 0}
            real_write = os.write

            def write(fd, data):
                if threading.get_ident() == loop:
                    counted["calls"] += 1
                    counted["bytes"] += len(data)
                return real_write(fd, data)

            first = ctl.stream.next_seq
            monkeypatch.setattr(os, "write", write)
            run = client.request("submit", source=MOVE, bind=False, timeout=30)
            wait_status(ctl.db_path, run["run_id"])
            monkeypatch.setattr(os, "write", real_write)
            frames = ctl.stream.next_seq - first
            status = client.request("status")
        assert status["subscribers"] == watchers  # nobody was cut off meanwhile
    finally:
        if drain is not None:
            drain.close()
    return {"frames": frames, "calls_per_frame": counted["calls"] / frames,
            "bytes_per_frame": counted["bytes"] / frames,
            "received": drain.frames if drain else 0}


def test_the_loops_work_per_frame_does_not_grow_with_subscribers(make_controller, monkeypatch):
    # 4 x: ticks 2.5 ms apart, more than the channel's coalescing interval, so each frame is
    # one write of its own whatever the number of watchers
    ctl = make_controller(time_scale=4.0, realtime=False, affinity=False,
                          heartbeat=30.0)  # the raw subscribers never ping
    none = _loop_writes_per_frame(ctl, 0, monkeypatch)
    many = _loop_writes_per_frame(ctl, 200, monkeypatch)
    assert none["frames"] > 100 and many["frames"] > 100
    assert many["received"] > 200 * 50  # the watchers really were fed, by the front
    for case in (none, many):
        assert case["calls_per_frame"] <= 1.02, case  # one non-blocking write per frame
    # the same bytes per frame (the frame itself, once), not a copy per subscriber
    assert many["bytes_per_frame"] <= none["bytes_per_frame"] * 1.05, (none, many)
    assert many["bytes_per_frame"] < 2000


# -- a core of its own ------------------------------------------------------------------------

INTERRUPTS = """\
           CPU0       CPU1       CPU2
 24:          1          0          0  IO-APIC   5-edge      ACPI:Ged
 36:          0     335743         12  PCI-MSIX-0000:00:02.0   1-edge      virtio1-req.0
 39:      21322          0          3  PCI-MSIX-0000:00:03.0   2-edge      virtio2-output.0
 40:          0          0  PCI-MSIX-0000:00:04.0   0-edge      virtio3-config
NMI:          0          0          0   Non-maskable interrupts
LOC:     907135     884001     800000   Local timer interrupts
"""


def test_device_interrupts_are_counted_per_cpu_from_the_numbered_lines():
    assert sched.device_interrupts(INTERRUPTS, {0, 1, 2}) == {0: 21323, 1: 335743, 2: 15}
    assert sched.device_interrupts(INTERRUPTS, {1}) == {1: 335743}
    assert sched.device_interrupts("", {0, 1}) == {}


def test_the_loops_core_is_the_one_with_fewest_device_interrupts():
    counts = sched.device_interrupts(INTERRUPTS, {0, 1, 2})
    assert sched.split_cores({0, 1, 2}, counts) == (2, frozenset({0, 1}))
    assert sched.split_cores({0, 1}, counts) == (0, frozenset({1}))
    assert sched.split_cores({0, 1, 2, 3}) == (3, frozenset({0, 1, 2}))  # ties: the highest
    assert sched.split_cores({5}) is None  # one core cannot be split
    assert sched.split_cores(set()) is None


class _Affinity:
    """os.sched_getaffinity / sched_setaffinity for a pretend machine of `cpus` cores."""

    def __init__(self, cpus: set[int], fail: bool = False) -> None:
        self.cpus, self.fail = cpus, fail
        self.masks: dict[int, set[int]] = {}
        self.calls: list[tuple[int, set[int]]] = []

    def get(self, tid: int) -> set[int]:
        return set(self.masks.get(tid, self.cpus))

    def set(self, tid: int, mask) -> None:
        if self.fail:
            raise PermissionError("not permitted")
        self.calls.append((tid, set(mask)))
        self.masks[tid] = set(mask)


@pytest.fixture
def affinity(monkeypatch):
    def make(cpus: set[int], fail: bool = False) -> _Affinity:
        fake = _Affinity(cpus, fail)
        monkeypatch.setattr(os, "sched_getaffinity", fake.get, raising=False)
        monkeypatch.setattr(os, "sched_setaffinity", fake.set, raising=False)
        monkeypatch.setattr(sched, "_read_interrupts", lambda: "")
        return fake
    return make


def _thread(name: str):
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait, name=name, daemon=True)
    thread.start()
    return thread, stop


def test_reserve_gives_the_loop_a_core_and_moves_our_other_threads_off_it(affinity):
    fake = affinity({0, 1, 2, 3})
    helper, stop_helper = _thread("controller-log")
    stranger, stop_stranger = _thread("somebody-else")
    try:
        scheduling = sched.Scheduling()
        assert scheduling.reserve(424242)
        assert (scheduling.core, scheduling.others) == (3, frozenset({0, 1, 2}))
        assert fake.masks[424242] == {3}
        assert fake.masks[helper.native_id] == {0, 1, 2}
        assert stranger.native_id not in fake.masks  # not ours: left where it is
        late, stop_late = _thread("controller-request_0")  # a worker started later
        try:
            scheduling.this_thread()  # (the worker's own call, made here for it)
            scheduling.helpers()
            assert fake.masks[late.native_id] == {0, 1, 2}
        finally:
            stop_late.set()
    finally:
        stop_helper.set()
        stop_stranger.set()


def test_an_adopted_thread_gets_its_cores_back_when_the_controller_closes(affinity):
    fake = affinity({0, 1})
    main, stop = _thread("main-of-the-cli")
    try:
        scheduling = sched.Scheduling()
        assert scheduling.reserve(777)
        scheduling.adopt(main)
        assert fake.masks[777] == {1}  # no interrupts counted: the highest-numbered core
        assert fake.masks[main.native_id] == {0}
        scheduling.release()
        assert fake.masks[main.native_id] == {0, 1}
    finally:
        stop.set()


def test_one_core_or_no_permission_changes_nothing(affinity):
    fake = affinity({0})
    scheduling = sched.Scheduling()
    assert not scheduling.reserve(99)
    assert scheduling.core is None and fake.calls == []
    fake = affinity({0, 1}, fail=True)
    scheduling = sched.Scheduling()
    assert not scheduling.reserve(99)
    assert scheduling.core is None and scheduling.others is None
    assert scheduling.helpers() == 0


def test_the_front_keeps_to_the_cores_it_is_given(monkeypatch):
    calls = []
    monkeypatch.setattr(os, "sched_setaffinity", lambda pid, mask: calls.append((pid, mask)),
                        raising=False)
    monkeypatch.setattr(os, "nice", lambda n: calls.append(("nice", n)))
    front_module.settle({"nice": 0, "cpus": [0, 2]})
    assert calls == [(0, {0, 2})]
    calls.clear()
    front_module.settle({"nice": 10, "cpus": None})
    assert calls == [("nice", 10)]


@pytest.mark.skipif(not LINUX or len(getattr(os, "sched_getaffinity", lambda _: {0})(0)) < 2,
                    reason="needs Linux and two cores or more")
def test_at_real_time_the_loop_has_its_core_and_the_front_the_others(make_controller):
    before = os.sched_getaffinity(0)
    ctl = make_controller(time_scale=1.0, realtime=False)
    core, others = ctl.scheduling.core, ctl.scheduling.others
    assert core is not None and others and core not in others
    assert os.sched_getaffinity(ctl.runner._thread.native_id) == {core}
    log_thread = next(t for t in threading.enumerate() if t.name == "controller-log")
    assert os.sched_getaffinity(log_thread.native_id) == set(others)
    front = ctl.server.front_pid
    _wait(lambda: os.sched_getaffinity(front) == set(others), what="the front to settle")
    with Client(*ctl.address, timeout=30) as client:
        assert client.request("status")["loop"]["core"] == core
    assert os.sched_getaffinity(0) == before  # the test's own thread is not ours: untouched


def test_without_affinity_or_faster_than_real_time_no_core_is_reserved(make_controller):
    everything = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    for ctl in (make_controller(time_scale=1.0, realtime=False, affinity=False),
                make_controller(time_scale=20.0)):
        assert ctl.scheduling.core is None
        assert ctl.server._config(0) and ctl.server._front_cpus() is None
        if everything is not None:
            assert os.sched_getaffinity(ctl.runner._thread.native_id) == everything


# -- waking before the deadline (sched.sleep_until) ---------------------------------------------

class _Clock:
    """A clock that advances by `step` at each reading and by what is slept."""

    def __init__(self, step: float = 1e-6) -> None:
        self.now, self.step = 0.0, step
        self.slept: list[float] = []
        self.readings = 0

    def __call__(self) -> float:
        self.now += self.step
        self.readings += 1
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.now += seconds


def test_sleep_until_sleeps_to_just_before_the_deadline_then_spins_to_it():
    clock = _Clock()
    sched.sleep_until(0.01, early=0.0005, clock=clock, sleep=clock.sleep)
    assert len(clock.slept) == 1
    assert clock.slept[0] == pytest.approx(0.01 - 0.0005 - 1e-6)
    assert clock.readings > 100  # it spun through the last 0.5 ms, reading the clock
    assert 0.01 <= clock.now <= 0.01 + 2e-6  # and stopped at the deadline


def test_sleep_until_does_not_sleep_inside_the_margin_nor_past_the_deadline():
    clock = _Clock()
    clock.now = 0.0098
    sched.sleep_until(0.01, early=0.0005, clock=clock, sleep=clock.sleep)
    assert clock.slept == [] and clock.now >= 0.01
    clock = _Clock()
    clock.now = 0.02  # already late: return at once
    sched.sleep_until(0.01, early=0.0005, clock=clock, sleep=clock.sleep)
    assert clock.slept == [] and clock.readings == 2


def test_without_a_margin_sleep_until_is_a_plain_sleep():
    clock = _Clock()
    sched.sleep_until(0.01, early=0.0, clock=clock, sleep=clock.sleep)
    assert clock.slept == [pytest.approx(0.01 - 1e-6)]
    assert clock.readings == 2
