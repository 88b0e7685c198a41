"""Issue 11: the controller's checker has a time and memory budget, its own refusal code, and a
check over budget is killed (not left running while the next submit waits)."""

from __future__ import annotations

import os

import pytest

import runtime.controller.checker as checker_module
from runtime.controller.checker import Checker, CheckRefused
from runtime.controller.client import Client, RequestFailed

#: Costly to check and plan: 40,000 MOVES. Seconds of work, so a 0.3 s budget runs out.
COSTLY = ("POS a = XYZPR(300, 0, 300, -90, 0)\nPOS b = XYZPR(400, 50, 250, -90, 0)\n"
          "REPEAT 20000\n  MOVES a\n  MOVES b\nEND\n")


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_check_over_its_time_budget_is_refused_and_its_worker_killed(robot):
    checker = Checker(robot, seconds=0.3)
    try:
        checker.ready()
        old = checker.worker_pid
        with pytest.raises(CheckRefused) as info:
            checker.check(COSTLY, "costly.robot")
        assert info.value.code == "check_budget" and info.value.budget == "time"
        assert _gone(old)  # killed and reaped, not left computing
        assert checker.worker_pid != old
        checker.seconds = 60.0  # the fresh worker may still be warming on a busy machine
        assert checker.check("HOME\n", "next.robot").errors == 0  # a fresh worker serves
    finally:
        checker.close()


def test_check_over_its_memory_budget_is_refused(robot):
    checker = Checker(robot, memory=1)  # any worker is above one byte once it works
    try:
        with pytest.raises(CheckRefused) as info:
            checker.check(COSTLY, "costly.robot")
        assert info.value.budget == "memory" and "MiB" in str(info.value)
    finally:
        checker.close()


def test_closed_checker_leaves_no_worker(robot):
    checker = Checker(robot)
    checker.ready()
    pid = checker.worker_pid
    checker.close()
    assert _gone(pid)


def test_a_check_after_close_is_refused_by_name(robot):
    # found by mypy (`_worker` is None once closed): it was an AttributeError on None
    checker = Checker(robot)
    checker.close()
    with pytest.raises(RuntimeError, match="the checker is closed"):
        checker.check("HOME\n", "late.robot")


def test_submit_over_budget_gets_its_own_code_not_internal(make_controller, monkeypatch):
    monkeypatch.setattr(checker_module, "CHECK_SECONDS", 0.3)
    ctl = make_controller(inline_check=False, heartbeat=5.0)  # a worker starts in ~1 s
    with Client(*ctl.address) as client:
        with pytest.raises(RequestFailed) as info:
            client.request("submit", source=COSTLY, filename="costly.robot")
        assert info.value.code == "check_budget"
        assert info.value.error["budget"] == "time"
        run = client.request("runs", run_id=info.value.error["run_id"])["run"]
        assert run["status"] == "refused"
        ctl.checker.seconds = 60.0  # the next check, by a fresh worker, within a normal budget
        started = client.request("submit", source="HOME\n", filename="next.robot")
        assert started["ok"]


def test_worker_dies_when_the_controller_is_killed(tmp_path):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    owner = subprocess.Popen(
        [sys.executable, "-c", "from kinematics import load_robot\n"
         "from runtime.controller.checker import Checker\n"
         "c = Checker(load_robot(None)); c.ready(); print(c.worker_pid, flush=True)\n"
         "import time; time.sleep(600)\n"], cwd=root, stdout=subprocess.PIPE, text=True)
    try:
        worker = int(owner.stdout.readline())
        os.kill(owner.pid, signal.SIGKILL)  # kill -9: no cleanup runs in the owner
        owner.wait()
        for _ in range(100):  # the worker notices within a second; allow 10 on a busy machine
            if _gone(worker):
                break
            time.sleep(0.1)
        assert _gone(worker)
    finally:
        owner.kill()
