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
"""

from __future__ import annotations

import os
import threading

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


class Scheduling:
    """What the loop's process asked for and got; `helpers` again whenever threads appear."""

    def __init__(self) -> None:
        self.loop = "normal"
        self._promoted: set[int] = set()
        self._adopted: list[threading.Thread] = []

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
        if self.loop == "fifo" and tid not in self._promoted:
            self._promoted.add(tid)
            _realtime(tid, "SCHED_RR", HELPER_PRIORITY)

    def helpers(self) -> int:
        """Give the controller's other threads (new ones too) their real-time class; how
        many were promoted now. Only when the loop itself is real-time."""
        if self.loop != "fifo":
            return 0
        promoted = 0
        for thread in threading.enumerate():
            tid = thread.native_id
            ours = thread.name.startswith(PREFIX) and thread.name not in EXCLUDE
            if tid is None or tid in self._promoted or not (ours or thread in self._adopted):
                continue
            self._promoted.add(tid)
            promoted += _realtime(tid, "SCHED_RR", HELPER_PRIORITY)
        return promoted
