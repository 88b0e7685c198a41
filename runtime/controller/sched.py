"""Scheduling for the control loop's process: on a busy machine a tick must not queue behind
anything, neither for a processor nor for the interpreter lock.

The loop's thread asks for SCHED_FIFO (a real-time class: the kernel runs it the moment its
sleep ends, before any ordinary process such as the front or the clients). That alone is not
enough: when the loop wakes, another thread of this process (the log writer, a request
worker) may hold the interpreter lock, and if the kernel has preempted that thread for an
ordinary process the loop waits for it (a priority inversion through the lock). So the
process's other threads (named `controller-*`) get a real-time class too, below the loop's;
they use little processor time. Children never inherit it (SCHED_RESET_ON_FORK): the front,
the checker's worker and anything they start run in the normal class.

Where real-time classes are not permitted the loop's thread asks for a higher nice priority;
where that is not permitted either it runs as it is, and the front lowers its own priority
(front.NICE, server.Server._front_nice). Linux thread ids; elsewhere nothing changes.

A core of its own (`reserve`, with two cores or more). A real-time class decides who runs
next, not when: a kernel built without preemption of kernel code (PREEMPT_NONE, common on
virtual machines) lets a thread that woke up wait until the task on its core leaves the
kernel. With 1,000 watchers the front spends much of its time there (socket writes, the
loopback's receive processing, epoll over a thousand sockets), and the loop, woken on the
same core, waited for its system calls to end: p99 0.30 ms, max 0.39 ms from waking to
running, against 0.04 / 0.05 ms without watchers (`benchmarks/bench_controller.py --trace
--no-affinity`; with its own core 0.03 ms at p99). So the loop's thread gets one core (the one taking the fewest device
interrupts), and the front and the process's other threads get the others. Clients, and any
other process, still may run on the loop's core: only an isolated core (isolcpus, a cpuset)
keeps them away, which is the machine's configuration, not the controller's.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterable

LOOP_PRIORITY = 10  # low among real-time priorities: kernel threads that matter stay above
HELPER_PRIORITY = 1  # the process's other threads: above every ordinary task, below the loop
PREFIX = "controller-"  # threads of the controller's own (not a test's, not a client's)
EXCLUDE = ("controller-front",)  # the front, when it runs in-process (tests): never promoted


def _realtime(thread_id: int, policy_name: str, priority: int) -> bool:
    policy = getattr(os, policy_name, None)
    if policy is None or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(thread_id, policy | getattr(os, "SCHED_RESET_ON_FORK", 0),
                              os.sched_param(priority))
        return True
    except OSError:
        return False


WAKE_EARLY = 0.5e-3  # s before a deadline that `sleep_until` stops sleeping and spins


def sleep_until(deadline: float, early: float = WAKE_EARLY,
                clock: Callable[[], float] = time.perf_counter,
                sleep: Callable[[float], None] = time.sleep) -> None:
    """Sleep until `early` s before `deadline` (a `clock` time), then spin to it.

    Why spin: without kernel preemption (PREEMPT_NONE) a woken real-time thread waits for the
    system call running on its core to end, and a virtual machine's timer fires late, each by
    up to a few tenths of a millisecond under load (`bench_controller.py --trace`). Woken early, the thread is already on
    its core, in user mode, when the deadline comes, and nothing of the normal class can
    take it from it. The price is `early` / period of one core (5 % at 100 Hz), so callers
    pass early=0 faster than real time. The spin holds the interpreter lock: early must stay
    well below the switch interval (1 ms), which other threads wait before they ask for it.
    """
    delay = deadline - clock() - early
    if delay > 0:
        sleep(delay)
    while clock() < deadline:
        pass


def device_interrupts(text: str, cpus: Iterable[int]) -> dict[int, int]:
    """Device interrupts each CPU has taken, from /proc/interrupts (the numbered lines; the
    timer's and the processors' own, named lines, are everyone's alike)."""
    lines = text.splitlines()
    if not lines:
        return {}
    columns = [int(name[3:]) for name in lines[0].split() if name.startswith("CPU")]
    counts = dict.fromkeys(columns, 0)
    for line in lines[1:]:
        label, _, rest = line.partition(":")
        if not label.strip().isdigit():
            continue
        for cpu, field in zip(columns, rest.split()):
            if not field.isdigit():
                break
            counts[cpu] += int(field)
    wanted = set(cpus)
    return {cpu: n for cpu, n in counts.items() if cpu in wanted}


def split_cores(cpus: Iterable[int], interrupts: dict[int, int] | None = None
                ) -> tuple[int, frozenset[int]] | None:
    """(the loop's core, the others) from the cores this process may use; None with fewer
    than two (one core cannot be split). The loop's core takes the fewest device interrupts
    (ties: the highest-numbered, since CPU 0 usually takes the most)."""
    cores = sorted(set(cpus))
    if len(cores) < 2:
        return None
    counts = interrupts or {}
    core = min(cores, key=lambda c: (counts.get(c, 0), -c))
    return core, frozenset(c for c in cores if c != core)


def _read_interrupts() -> str:
    try:
        with open("/proc/interrupts") as handle:
            return handle.read()
    except OSError:
        return ""


class Scheduling:
    """What the loop's process asked for and got; `helpers` again whenever threads appear."""

    def __init__(self) -> None:
        self.loop = "normal"
        self.core: int | None = None  # the loop's own core, once `reserve` gave it one
        self.others: frozenset[int] | None = None  # the cores for everything else of ours
        self._promoted: set[int] = set()
        self._adopted: list[threading.Thread] = []
        self._placed: set[int] = set()  # threads moved to `others`
        self._restore: dict[int, set[int]] = {}  # adopted threads' masks before (for release)

    def adopt(self, thread: threading.Thread) -> None:
        """Treat `thread` as one of the controller's (the CLI's main thread, a benchmark's
        harness: any thread of the loop's process that takes the interpreter lock)."""
        self._adopted.append(thread)
        self.helpers()

    def promote(self, loop_thread: int | None) -> str:
        """The loop's thread first, then the helpers; what the loop got: "fifo", "nice -5" or
        "normal"."""
        if loop_thread is None:
            return self.loop
        self._promoted.add(loop_thread)
        if _realtime(loop_thread, "SCHED_FIFO", LOOP_PRIORITY):
            self.loop = "fifo"
            self.helpers()
        else:
            try:
                os.setpriority(os.PRIO_PROCESS, loop_thread, -5)
                self.loop = "nice -5"
            except (AttributeError, OSError):
                self.loop = "normal"
        return self.loop

    def this_thread(self) -> None:
        """A controller thread about to take work (a request worker, perhaps new): promoted
        now rather than at the next look."""
        tid = threading.get_native_id()
        if self.others is not None and tid not in self._placed:
            self._placed.add(tid)
            self._move(tid, False)
        if self.loop == "fifo" and tid not in self._promoted:
            self._promoted.add(tid)
            _realtime(tid, "SCHED_RR", HELPER_PRIORITY)

    def reserve(self, loop_thread: int | None) -> bool:
        """Give the loop's thread a core of its own and move the process's other threads of
        ours off it (new ones too, at each `helpers`); the front is told to go there too
        (server.py). False (nothing changed) with one core, or where affinity is not
        supported or not permitted."""
        if loop_thread is None or not hasattr(os, "sched_setaffinity"):
            return False
        try:
            split = split_cores(os.sched_getaffinity(0),
                                device_interrupts(_read_interrupts(), os.sched_getaffinity(0)))
            if split is None:
                return False
            os.sched_setaffinity(loop_thread, {split[0]})
        except OSError:
            return False
        self.core, self.others = split
        self._placed.add(loop_thread)
        self.helpers()
        return True

    def release(self) -> None:
        """The controller is closing: adopted threads (not ours: the CLI's, a benchmark's)
        get back the cores they had."""
        for thread in self._adopted:
            before = self._restore.pop(thread.native_id or -1, None)
            if before is not None and thread.is_alive():
                try:
                    os.sched_setaffinity(thread.native_id or 0, before)
                except OSError:
                    pass

    def helpers(self) -> int:
        """Give the controller's other threads (new ones too) their real-time class, when the
        loop itself is real-time, and move them off the loop's core, when it has one; how
        many were promoted now."""
        if self.loop != "fifo" and self.core is None:
            return 0
        promoted = 0
        for thread in threading.enumerate():
            tid = thread.native_id
            ours = thread.name.startswith(PREFIX) and thread.name not in EXCLUDE
            if tid is None or not (ours or thread in self._adopted):
                continue
            if self.others is not None and tid not in self._placed:
                self._placed.add(tid)
                self._move(tid, thread in self._adopted)
            if self.loop == "fifo" and tid not in self._promoted:
                self._promoted.add(tid)
                promoted += _realtime(tid, "SCHED_RR", HELPER_PRIORITY)
        return promoted

    def _move(self, tid: int, adopted: bool) -> None:
        assert self.others is not None
        try:
            if adopted:
                self._restore[tid] = os.sched_getaffinity(tid)
            os.sched_setaffinity(tid, self.others)
        except OSError:  # it ended meanwhile, or this is not permitted: it stays where it is
            pass
