"""A longer soak of the controller's fault handling than the test suite's: many randomized
link losses per policy, the front process killed mid-run under each policy, hostile sessions,
a SIGKILL and restart of a real controller process, and a crowd of watchers, with the loop's
lateness through it all.

    python benchmarks/soak_controller.py [--trials N] [--watchers N] [--kills N]
                                         [--front-kills N]

Prints one line per phase (trials, passes, the loop's lateness) and a summary. Exit 1 if any
trial failed. The trials are the ones tests/controller/test_faults.py runs, in larger numbers.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests", "controller"))

from fault_trials import (HOSTILE, Watchers, completed_runs_have_every_sample,  # noqa: E402
                          disconnect_trial, hostile_session, log_has_no_gaps, submit_and_wait)


def _late(ctl) -> dict:
    s = ctl.runner.stats.summary()
    return {k: s[k] for k in ("ticks", "late_ms_p50", "late_ms_p99", "late_ms_max", "resyncs")}


def soak_disconnects(robot, policy: str, trials: int, seed: int) -> dict:
    from runtime.controller.app import Controller, Options

    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=os.path.join(tmp, "s.db"), time_scale=30.0,
                                        arm="ideal", link_loss=policy, heartbeat=0.25)).start()
        try:
            rng = random.Random(seed)
            results = [disconnect_trial(ctl, rng, policy) for _ in range(trials)]
            gaps = not log_has_no_gaps(ctl.db_path)
            short = completed_runs_have_every_sample(ctl.db_path)
            late = _late(ctl)
        finally:
            ctl.close()
    passes = sum(r.ok for r in results)
    failed = [(r.way, r.delay, r.status) for r in results if not r.ok][:5]
    return {"phase": f"disconnects ({policy})", "scale": 30.0, "trials": trials, "passes": passes,
            "policy_applied": sum(r.applied for r in results), "log_gaps": gaps,
            "runs_missing_samples": len(short), "failed": failed, **late}


def soak_hostile_and_watchers(robot, sessions: int, watchers: int) -> dict:
    from runtime.controller.app import Controller, Options

    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=os.path.join(tmp, "h.db"), time_scale=5.0,
                                        arm="ideal", heartbeat=5.0, client_queue=65536,
                                        max_connections=watchers + 64)).start()
        crowd = None
        try:
            crowd = Watchers(ctl.address, watchers)
            ok = 0
            for _ in range(sessions):
                replies, errors, alive = hostile_session(ctl.address)
                ok += alive and replies == len(HOSTILE) + 1
                crowd.pump(0.05, ping_every=1.0)
            ctl.runner.stats.recent.clear()
            ctl.runner.stats.max_late = 0.0
            import threading
            result: dict = {}
            runner = threading.Thread(target=lambda: result.update(submit_and_wait(ctl)))
            runner.start()
            crowd.pump(120, ping_every=1.0, until_event="run_completed")
            runner.join(timeout=120)
            late = _late(ctl)
            seen = len(crowd.done)
            lost = crowd.lost
        finally:
            if crowd is not None:
                crowd.close()
            ctl.close()
    return {"phase": f"hostile sessions + {watchers} watchers", "scale": 5.0,
            "trials": sessions + 1,
            "passes": ok + (result.get("status") == "completed" and seen == watchers),
            "watchers_saw_the_end": seen, "watchers_dropped": lost, **late}


def soak_front_kills(robot, policy: str, kills: int, seed: int) -> dict:
    """The front process killed (SIGKILL) at a random moment of a bound run: the loop goes on,
    the policy applies, a new front serves on the same port."""
    from runtime.controller.app import Controller, Options
    from runtime.controller.client import Client, LinkError

    from ctl_helpers import SHORT, events, wait_status

    expected = {"continue": "completed", "hold": "completed", "stop": "stopped"}[policy]
    rng = random.Random(seed)
    passes = 0
    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=os.path.join(tmp, "f.db"), time_scale=10.0,
                                        arm="ideal", link_loss=policy, heartbeat=1.0)).start()
        try:
            for _ in range(kills):
                old = ctl.server.front_pid
                client = Client(*ctl.address, timeout=30)
                try:
                    started = client.request("submit", source=SHORT, timeout=60)
                    time.sleep(rng.uniform(0.0, 1.0))  # the run lasts 1.3 s at 10 ×
                    os.kill(old, signal.SIGKILL)
                finally:
                    try:
                        client.close()
                    except (OSError, LinkError):
                        pass
                deadline = time.monotonic() + 30
                while ctl.server.front_pid in (None, old) and time.monotonic() < deadline:
                    time.sleep(0.02)
                with Client(*ctl.address, timeout=30) as again:
                    while time.monotonic() < deadline:
                        state = again.request("status")["state"]
                        if state == "paused" and policy == "hold":
                            again.request("resume", bind=False)
                        if state in ("idle", "stopped"):
                            break
                        time.sleep(0.05)
                    row = wait_status(ctl.db_path, started["run_id"], timeout=60)
                    if row["status"] == "stopped":  # home again for the next trial
                        home = again.request("home", bind=False)
                        wait_status(ctl.db_path, home["run_id"], timeout=60)
                ctl.log.barrier(5.0)
                applied = [e for e in events(ctl.db_path, "policy_applied")
                           if e["run"] == started["run_id"]]
                ended = events(ctl.db_path, "front_ended")[-1]
                if applied:  # killed while the run was bound: the policy decides
                    passes += applied[0]["reason"] == "front_ended" and row["status"] == expected
                else:  # killed after the run had ended: it completed, before the kill
                    passes += row["status"] == "completed" and ended["seq"] > row["last_seq"]
            gaps = not log_has_no_gaps(ctl.db_path)
            late = _late(ctl)
        finally:
            ctl.close()
    return {"phase": f"front killed ({policy})", "scale": 10.0, "trials": kills,
            "passes": passes if not gaps else 0, "log_gaps": gaps, **late}


def soak_kills(kills: int) -> dict:
    """A real controller process (checker in its worker) killed mid-run, restarted, homed."""
    from runtime.controller.client import Client
    from runtime.controller.lifeline import _stat, descendants

    from ctl_helpers import SHORT, harness_cmd, wait_status

    passes = 0
    with tempfile.TemporaryDirectory() as tmp:
        db = os.path.join(tmp, "k.db")
        for _ in range(kills):
            proc = subprocess.Popen(harness_cmd("controller", "--port", "0", "--arm", "ideal",
                                                "--db", db, "--time-scale", "5"),
                                    cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                    text=True)
            port = int(re.search(r":(\d+) ", proc.stdout.readline()).group(1))
            ok = True
            try:
                with Client("127.0.0.1", port) as client:
                    if not client.request("status")["homed"]:
                        home = client.request("home", bind=False)
                        wait_status(db, home["run_id"], timeout=60)
                    started = client.request("submit", source=SHORT, bind=False, timeout=60)
                    time.sleep(0.5)
                children = descendants(proc.pid)
                proc.send_signal(signal.SIGKILL)
                proc.wait(timeout=10)
                deadline = time.monotonic() + 30
                while time.monotonic() < deadline and any(
                        (_stat(p) or (0, None))[1] == s for p, s in children.items()):
                    time.sleep(0.1)
                ok = not any((_stat(p) or (0, None))[1] == s and _zombie(p) is False
                             for p, s in children.items())
                ok = ok and bool(children)
                run_id = started["run_id"]
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
                proc.stdout.close()
            passes += ok
        # the last restart: every cut-off run is `interrupted`
        proc = subprocess.Popen(harness_cmd("controller", "--port", "0", "--arm", "ideal", "--db",
                                            db), cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
        proc.stdout.readline()
        try:
            interrupted = wait_status(db, run_id, statuses=("interrupted",), timeout=30)
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
            proc.stdout.close()
    return {"phase": "kill -9 and restart", "trials": kills, "passes": passes,
            "last_run_marked": interrupted["status"]}


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            return handle.read().rsplit(b")", 1)[1].split()[0] == b"Z"
    except OSError:
        return True


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--trials", type=int, default=100, help="disconnects per policy")
    parser.add_argument("--sessions", type=int, default=20, help="hostile sessions")
    parser.add_argument("--watchers", type=int, default=500)
    parser.add_argument("--kills", type=int, default=5)
    parser.add_argument("--front-kills", type=int, default=10, help="front kills per policy")
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args()
    sys.setswitchinterval(0.001)
    from kinematics import load_robot

    robot = load_robot(None)
    lines = [soak_disconnects(robot, p, args.trials, args.seed + i)
             for i, p in enumerate(("continue", "hold", "stop"))]
    for line in lines:
        print(line, flush=True)
    for i, policy in enumerate(("continue", "hold", "stop")):
        lines.append(soak_front_kills(robot, policy, args.front_kills, args.seed + 10 + i))
        print(lines[-1], flush=True)
    lines.append(soak_hostile_and_watchers(robot, args.sessions, args.watchers))
    print(lines[-1], flush=True)
    if sys.platform.startswith("linux"):
        lines.append(soak_kills(args.kills))
        print(lines[-1], flush=True)
    trials = sum(x["trials"] for x in lines)
    passes = sum(x["passes"] for x in lines)
    print({"summary": "soak", "trials": trials, "passes": passes,
           "worst_late_ms_p99": max(x.get("late_ms_p99", 0) for x in lines)}, flush=True)
    return 0 if passes == trials else 1


if __name__ == "__main__":
    sys.exit(main())
