"""Controller figures: loop lateness, the highest sustainable telemetry rate, log throughput.

    python benchmarks/bench_controller.py [--quick]

The loop runs in this process with the ideal arm (the arm's own cost is not measured), the
checker in its worker process, and the interpreter switch interval the CLI sets (1 ms).
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))


def _run(scale: float, subscribers: int, source: str, robot) -> dict:
    from runtime.controller.app import Controller, Options
    from runtime.controller.client import Client

    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=os.path.join(tmp, "b.db"), time_scale=scale,
                                        arm="ideal")).start()
        gc.freeze()  # as the CLI does: startup objects are never scanned again
        watchers = [Client(*ctl.address) for _ in range(subscribers)]
        try:
            for w in watchers:
                w.request("subscribe")
            with Client(*ctl.address) as client:
                started = client.request("submit", source=source, bind=False, timeout=60)
                stats = ctl.runner.stats
                stats.recent.clear()
                stats.max_late = stats.max_work = 0.0
                ticks0, wall0 = stats.ticks, time.perf_counter()
                # the run may not have started when submit answers; a fast run may be over
                # before the first look: wait for it to start, then for it to end
                run_id = started["run_id"]
                while (ctl.runner.snapshot["state"] != "running"
                       and (ctl.runner.snapshot.get("last_run") or {}).get("run") != run_id
                       and time.perf_counter() - wall0 < 5):
                    time.sleep(0.001)
                while ctl.runner.snapshot["state"] == "running":
                    time.sleep(0.02)
                    for w in watchers:  # keep up: drain what arrived
                        while w.next_event(timeout=0) is not None:
                            pass
                wall = time.perf_counter() - wall0
                rate = (stats.ticks - ticks0) / wall
                out = {"scale": scale, "subscribers": subscribers,
                       "target_hz": round(scale / ctl.runner.period),
                       "achieved_hz": round(rate), **stats.summary(),
                       "log_dropped": ctl.log.dropped}
        finally:
            for w in watchers:
                w.close()
            ctl.close()
    return out


def _log_throughput(rows: int) -> dict:
    from runtime.controller.log import LogWriter, recover

    body = ('{"event":"telemetry","seq":0,"t":1.0,"state":"running","run":1,"line":12,'
            '"tau":1.0,"rate":1.0,"q_ref":[0.1,2.099283,-1.658412,-1.550027,0.0],'
            '"q":[0.1,2.099283,-1.658412,-1.550027,0.0],"tip_mm":[169.075,0.0,504.222],'
            '"tip_error_mm":0.0,"gripper_ref_mm":60.0,"gripper_mm":60.0}')
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "t.db")
        recover(path)
        log = LogWriter(path)
        start = time.perf_counter()
        for seq in range(rows):
            log.record("telemetry", seq, 1, None, body)
        queued = time.perf_counter() - start
        log.barrier(120)
        total = time.perf_counter() - start
        log.close()
    return {"rows": rows, "enqueue_us_per_row": round(queued / rows * 1e6, 2),
            "rows_per_s": round(rows / total), "max_commit_ms": round(log.max_commit_s * 1e3, 1),
            "dropped": log.dropped}


def _bare_sleep_loop(period: float = 0.01, ticks: int = 1500) -> dict:
    """The machine's own jitter: a loop that only sleeps to absolute deadlines, like the
    controller's, with no work. Its lateness is the floor the controller cannot beat here."""
    deadline = time.perf_counter()
    late = []
    for _ in range(ticks):
        late.append(max(0.0, time.perf_counter() - deadline))
        deadline += period
        delay = deadline - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    late.sort()
    return {"case": "bare sleep loop, 100 Hz", "late_ms_p50": round(late[len(late) // 2] * 1e3, 3),
            "late_ms_p99": round(late[int(0.99 * len(late))] * 1e3, 3), "late_ms_max": round(late[-1] * 1e3, 3)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    sys.setswitchinterval(0.001)
    from kinematics import load_robot

    robot = load_robot(None)
    root = os.path.join(os.path.dirname(__file__), "..", "examples")
    source = open(os.path.join(root, "pick_and_place.robot")).read()  # 24.1 s planned
    cases = [(1.0, 0), (20.0, 0), (20.0, 2), (50.0, 0), (100.0, 0)]
    if args.quick:
        cases = [(20.0, 0), (20.0, 2)]
    print(_bare_sleep_loop(ticks=500 if args.quick else 1500), flush=True)
    for scale, subs in cases:
        if scale == 1.0:
            short = "SPEED 50\nMOVEJ JOINTS(30, 90, -90, -60, 0)\nHOME\n"
            print(_run(scale, subs, short, robot), flush=True)
        else:
            print(_run(scale, subs, source, robot), flush=True)
    print(_log_throughput(50_000 if args.quick else 200_000), flush=True)


if __name__ == "__main__":
    main()
