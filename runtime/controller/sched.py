"""Scheduling for the control loop: on a busy machine its tick must not queue behind anything.

The loop's thread asks for SCHED_FIFO (a real-time class: the kernel runs it the moment its
sleep ends, before any ordinary process such as the front or the clients); where that is not
permitted it asks for a higher nice priority; where that is not permitted either it runs as
it is (the front process still lowers its own priority, front.NICE). Linux thread ids; on
other systems nothing changes.
"""

from __future__ import annotations

import os

FIFO_PRIORITY = 10  # low among real-time priorities: kernel threads that matter stay above


def promote(thread_id: int | None) -> str:
    """Raise a thread's scheduling; what it got: "fifo", "nice -5" or "normal"."""
    if thread_id is None:
        return "normal"
    try:
        os.sched_setscheduler(thread_id, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
        return "fifo"
    except (AttributeError, OSError):
        pass
    try:
        os.setpriority(os.PRIO_PROCESS, thread_id, -5)
        return "nice -5"
    except (AttributeError, OSError):
        return "normal"
